// For `mcloc evaluate --fusion`: run the wheel odometry + fusion EKF on the simulated lab's own
// wheel ticks and ground truth, with the position fixes the evaluation triangulated from its
// renders, and return the fusion metrics (fused_rms_m, vision_rms_m, odometry_rms_m, nees_mean, ...).
#pragma once

#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <nlohmann/json.hpp>

#include <vector>

namespace mcl::tools {

struct LabFusionOptions {
  double tick_rate_hz = 50.0;  // sim_lab publishes wheel_ticks at 50 Hz
  double latency_s = 0.15;     // fixes reach the localizer this long after their stamp
  // Odometry noise model of the filter (the lab robot's geometry comes from the lab itself).
  double slip_variance_m2_per_m = motion::WheelNoise{}.slip_variance_m2_per_m;
};

// Ticks and truth of the lab from t0_s to t1_s, fixes as given (stamp = their frame's time).
motion::FusionEvaluation evaluate_fusion_on_lab(const sim::Lab& lab, const std::vector<motion::FixRecord>& fixes,
                                                double t0_s, double t1_s, const LabFusionOptions& options = {});

}  // namespace mcl::tools
