#include "fusion_on_lab.hpp"

#include "multicam_localization/sim/evaluation.hpp"

#include <cmath>
#include <stdexcept>

namespace mcl::tools {

motion::FusionEvaluation evaluate_fusion_on_lab(const sim::Lab& lab, const std::vector<motion::FixRecord>& fixes_in,
                                                double t0_s, double t1_s, const LabFusionOptions& options) {
  if (!(t1_s > t0_s)) throw std::invalid_argument("evaluate_fusion_on_lab: the time span is empty");
  if (!(options.tick_rate_hz > 0.0)) throw std::invalid_argument("evaluate_fusion_on_lab: tick_rate_hz must be > 0");
  motion::FusionInputs inputs = sim::lab_ticks_and_truth(lab, t0_s, t1_s, options.tick_rate_hz);
  inputs.fixes = fixes_in;
  for (auto& f : inputs.fixes) f.arrival_t = f.t + options.latency_s;
  motion::FusionParams config;
  config.robot = sim::robot_params_of(lab, options.slip_variance_m2_per_m);
  return motion::evaluate_fusion(config, inputs);
}

}  // namespace mcl::tools
