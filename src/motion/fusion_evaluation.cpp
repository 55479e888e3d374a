#include "multicam_localization/motion/fusion_evaluation.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::motion {

Pose2D interpolate_truth(const std::vector<TruthRecord>& truth, double t) {
  if (truth.empty()) throw std::invalid_argument("interpolate_truth: no truth samples");
  if (t <= truth.front().t) return truth.front().map_base;
  if (t >= truth.back().t) return truth.back().map_base;
  const auto it =
      std::upper_bound(truth.begin(), truth.end(), t, [](double v, const TruthRecord& r) { return v < r.t; });
  const TruthRecord& b = *it;
  const TruthRecord& a = *(it - 1);
  const double alpha = (t - a.t) / (b.t - a.t);
  return {a.map_base.x + alpha * (b.map_base.x - a.map_base.x), a.map_base.y + alpha * (b.map_base.y - a.map_base.y),
          wrap_angle(a.map_base.yaw + alpha * wrap_angle(b.map_base.yaw - a.map_base.yaw))};
}

FusionEvaluation evaluate_fusion(const FusionParams& config, const std::vector<TickRecord>& ticks,
                                 const std::vector<FixRecord>& fixes, const std::vector<TruthRecord>& truth,
                                 const EvaluationOptions& options) {
  FusionInputs inputs;
  inputs.ticks = ticks;
  inputs.fixes = fixes;
  inputs.truth = truth;
  return evaluate_fusion(config, inputs, options);
}

namespace {

// The fixes and camera observations in arrival order (the order a node receives them); throws on
// unsorted ticks or truth, or an observation of a camera not given.
struct ArrivalOrder {
  std::vector<FixRecord> fixes;
  std::vector<CameraObservationRecord> observations;
};

ArrivalOrder checked_arrivals(const FusionInputs& inputs) {
  if (inputs.ticks.empty()) throw std::invalid_argument("evaluate_fusion: no wheel ticks");
  if (inputs.truth.empty()) throw std::invalid_argument("evaluate_fusion: no ground truth");
  for (size_t i = 1; i < inputs.ticks.size(); ++i)
    if (inputs.ticks[i].t < inputs.ticks[i - 1].t)
      throw std::invalid_argument("evaluate_fusion: ticks must be sorted by time");
  for (size_t i = 1; i < inputs.truth.size(); ++i)
    if (inputs.truth[i].t < inputs.truth[i - 1].t)
      throw std::invalid_argument("evaluate_fusion: truth must be sorted by time");
  ArrivalOrder a{inputs.fixes, inputs.observations};
  for (auto& f : a.fixes)
    if (!std::isfinite(f.arrival_t)) f.arrival_t = f.t;
  std::stable_sort(a.fixes.begin(), a.fixes.end(),
                   [](const FixRecord& x, const FixRecord& y) { return x.arrival_t < y.arrival_t; });
  for (const auto& ob : a.observations)
    if (ob.camera < 0 || ob.camera >= static_cast<int>(inputs.cameras.size()))
      throw std::invalid_argument("evaluate_fusion: an observation names camera " + std::to_string(ob.camera) +
                                  ", beyond the " + std::to_string(inputs.cameras.size()) + " cameras given");
  std::stable_sort(
      a.observations.begin(), a.observations.end(),
      [](const CameraObservationRecord& x, const CameraObservationRecord& y) { return x.arrival_s < y.arrival_s; });
  return a;
}

// A camera observation as the localizer hands it over: the candidate nearest the prediction, at
// its row's exposure.
void add_observation(FusionFilter& filter, const CameraObservationRecord& ob) {
  if (ob.candidates.empty()) {
    filter.add_camera_observation(ob.camera, ob.stamp_s, ob.pixel_px, ob.cov_px2);
    return;
  }
  const auto& c = ob.candidates[pick_marker_candidate(filter.predicted_pixel(ob.camera), ob.candidates)];
  filter.add_camera_observation(ob.camera, ob.stamp_s + c.exposure_offset_s, c.pixel_px, c.cov_px2);
}

// Squared errors and NEES summed over the samples, turned into the evaluation's figures.
struct ErrorSums {
  double fused2 = 0.0, odom2 = 0.0, vision2 = 0.0, nees = 0.0, nees_xy = 0.0, nees_yaw = 0.0;
  int vision_n = 0, nees_n = 0;

  void add_nees(const Eigen::Vector3d& e, const Eigen::Matrix3d& P) {
    nees += e.dot(P.ldlt().solve(e));
    nees_xy += e.head<2>().dot(P.topLeftCorner<2, 2>().ldlt().solve(e.head<2>()));
    nees_yaw += e[2] * e[2] / P(2, 2);
    ++nees_n;
  }
  void finish(FusionEvaluation& ev) const {
    if (ev.samples > 0) {
      ev.fused_rms_m = std::sqrt(fused2 / ev.samples);
      ev.odometry_rms_m = std::sqrt(odom2 / ev.samples);
    }
    ev.vision_rms_m = vision_n > 0 ? std::sqrt(vision2 / vision_n) : NAN;
    ev.nees_mean = nees_n > 0 ? nees / nees_n : NAN;
    ev.nees_position_mean = nees_n > 0 ? nees_xy / nees_n : NAN;
    ev.nees_yaw_mean = nees_n > 0 ? nees_yaw / nees_n : NAN;
  }
};

// A position fix handed to the filter, and its horizontal error against the truth's marker
// (non-finite fixes are handed over but not scored).
void add_fix_and_score_vision(FusionFilter& filter, const FixRecord& f, const std::vector<TruthRecord>& truth,
                              const Eigen::Vector3d& marker_offset_m, ErrorSums& sums) {
  const Eigen::Vector3d& o = marker_offset_m;
  filter.add_position_fix(f.t, f.p_m, f.cov_m2);
  const Pose2D tr = interpolate_truth(truth, f.t);
  const Eigen::Vector2d marker(tr.x + std::cos(tr.yaw) * o.x() - std::sin(tr.yaw) * o.y(),
                               tr.y + std::sin(tr.yaw) * o.x() + std::cos(tr.yaw) * o.y());
  if (f.p_m.allFinite()) {
    sums.vision2 += (f.p_m.head<2>() - marker).squaredNorm();
    ++sums.vision_n;
  }
}

// The filter's own figures at the end of the run: its statistics, wheel scales and cameras.
void record_filter_figures(const FusionFilter& filter, FusionEvaluation& ev) {
  ev.stats = filter.stats();
  ev.wheel_scale_errors = filter.wheel_scale_errors();
  ev.wheel_scale_std = filter.wheel_scale_covariance().diagonal().cwiseSqrt();
  for (int c = 0; c < filter.num_cameras(); ++c) {
    ev.cameras.push_back({filter.camera(c).name, filter.camera_stats(c), filter.time_offset_s(c),
                          filter.time_offset_std_s(c), filter.stamp_jitter_s(c), filter.pixel_noise_scale(c)});
  }
}

}  // namespace

FusionEvaluation evaluate_fusion(const FusionParams& config, const FusionInputs& inputs,
                                 const EvaluationOptions& options) {
  const auto& ticks = inputs.ticks;
  const auto& truth = inputs.truth;
  const ArrivalOrder arrivals = checked_arrivals(inputs);
  const auto& fixes = arrivals.fixes;
  const auto& observations = arrivals.observations;

  FusionFilter filter(config);
  for (const auto& c : inputs.cameras) filter.add_camera(c.model, c.timing);
  DiffDriveOdometry odom(config.robot);
  const Pose2D start = interpolate_truth(truth, ticks.front().t);
  if (options.initialize_from_truth)
    filter.set_pose(
        ticks.front().t, start,
        Eigen::Vector3d(options.initial_std_m * options.initial_std_m, options.initial_std_m * options.initial_std_m,
                        options.initial_yaw_std_rad * options.initial_yaw_std_rad)
            .asDiagonal());
  const Eigen::Vector3d& o = config.robot.marker_offset_m;
  FusionEvaluation ev;
  ErrorSums sums;
  size_t next_fix = 0, next_observation = 0;
  for (const auto& tk : ticks) {
    while (next_observation < observations.size() && observations[next_observation].arrival_s <= tk.t)
      add_observation(filter, observations[next_observation++]);
    while (next_fix < fixes.size() && fixes[next_fix].arrival_t <= tk.t)
      add_fix_and_score_vision(filter, fixes[next_fix++], truth, o, sums);
    odom.update(tk.t, tk.left, tk.right);
    filter.add_odometry(tk.t, odom.pose());
    if (!filter.initialized()) continue;
    const Pose2D tr = interpolate_truth(truth, tk.t);
    const Pose2D est = filter.map_base();
    const Pose2D dead = compose(start, odom.pose());
    const Eigen::Vector3d e(tr.x - est.x, tr.y - est.y, wrap_angle(tr.yaw - est.yaw));
    sums.fused2 += e.head<2>().squaredNorm();
    ev.fused_max_m = std::max(ev.fused_max_m, e.head<2>().norm());
    const double od2 = std::pow(dead.x - tr.x, 2) + std::pow(dead.y - tr.y, 2);
    sums.odom2 += od2;
    ev.odometry_final_m = std::sqrt(od2);
    ++ev.samples;
    const Eigen::Matrix3d P = filter.pose_covariance();
    if (tk.t - ticks.front().t >= options.nees_skip_s) sums.add_nees(e, P);
    if (options.keep_trajectory) ev.trajectory.push_back({tk.t, tr, est, dead, P});
  }
  sums.finish(ev);
  record_filter_figures(filter, ev);
  return ev;
}

}  // namespace mcl::motion
