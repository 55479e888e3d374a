// The triangulator's dynamic_reconfigure settings (cfg/Triangulator.cfg) as core options.
#pragma once

#include "multicam_localization/TriangulatorConfig.h"
#include "multicam_localization/geometry/triangulation.hpp"

namespace mcl::nodelets {

struct TriangulatorParams {
  geometry::TriangulationOptions options;
  double fixed_height_variance_m2 = 0;  // fixed_height_sigma_m^2
  double marker_radius_m = 0;
  double height_gate_m = 0;              // options.height_gate_m once the marker's height is known from tf (0: no gate)
  double window_s = 0, max_delay_s = 0;  // the synchronizer's timing
};
// `base`: the options the config does not set. Throws std::invalid_argument
// "~subset must be 'all' or 'best-pair', got '<x>': previous settings kept".
TriangulatorParams triangulator_params_from_config(const multicam_localization::TriangulatorConfig& c,
                                                   const geometry::TriangulationOptions& base);

}  // namespace mcl::nodelets
