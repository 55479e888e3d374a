// The stereo_avoidance's dynamic_reconfigure values (cfg/StereoAvoidance.cfg) as core parameters.
#pragma once

#include "multicam_localization/StereoAvoidanceConfig.h"
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"

namespace mcl::nodelets {

// The matcher's parameters, snapped to what the matchers accept (stereo::snapped); the snapped
// num_disparities and block_size are written back into c, so the GUI shows the values in use.
stereo::MatcherParams matcher_params_from_config(multicam_localization::StereoAvoidanceConfig& c);
stereo::AvoidanceParams avoidance_params_from_config(const multicam_localization::StereoAvoidanceConfig& c);

}  // namespace mcl::nodelets
