#include "fusion_on_lab.hpp"

#include "multicam_localization/sim/evaluation.hpp"

#include <cmath>
#include <stdexcept>

namespace mcl::tools {

motion::FusionEvaluation evaluate_fusion_on_lab(const sim::Lab& lab, const std::vector<motion::FixRecord>& fixes_in,
                                                double t0_s, double t1_s, const LabFusionOptions& options) {
  if (!(t1_s > t0_s)) throw std::invalid_argument("evaluate_fusion_on_lab: the time span is empty");
  if (!(options.tick_rate_hz > 0.0)) throw std::invalid_argument("evaluate_fusion_on_lab: tick_rate_hz must be > 0");
  std::vector<motion::TickRecord> ticks;
  std::vector<motion::TruthRecord> truth;
  const long n = std::lround((t1_s - t0_s) * options.tick_rate_hz);
  for (long i = 0; i <= n; ++i) {
    const double t = t0_s + static_cast<double>(i) / options.tick_rate_hz;
    const auto w = lab.wheel_ticks(t);
    ticks.push_back({t, w.left, w.right});
    const auto p = lab.robot().pose(t);
    truth.push_back({t, {p.x_m, p.y_m, p.yaw_rad}});
  }
  std::vector<motion::FixRecord> fixes = fixes_in;
  for (auto& f : fixes) f.arrival_t = f.t + options.latency_s;
  motion::FusionConfig config;
  config.robot = sim::robot_params_of(lab, options.slip_variance_m2_per_m);
  return motion::evaluate_fusion(config, ticks, fixes, truth);
}

}  // namespace mcl::tools
