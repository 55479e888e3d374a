// FusionFilter's history and rules: measurements kept in time order and re-applied when a late
// one arrives, the start-up (first fix, yaw from the motion, single-view seeds), restarts and the
// public API. The maths of one step on one snapshot (predict, correct, the projection model) is in
// fusion_filter_model.cpp, as robot_localization keeps its EKF apart from its measurement queue.
#include "multicam_localization/motion/fusion_filter.hpp"

#include "fusion_filter_internal.hpp"

#include "multicam_localization/geometry/triangulation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::motion {

namespace {

Pose2D inverse(const Pose2D& p) { return relative(p, Pose2D{}); }

bool finite_psd(const Eigen::Matrix2d& M) {
  if (!M.allFinite() || (M - M.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + M.cwiseAbs().maxCoeff()))
    return false;
  Eigen::LLT<Eigen::Matrix2d> llt(M);
  return llt.info() == Eigen::Success && M(0, 0) > 0.0 && M(1, 1) > 0.0;
}

}  // namespace

FusionFilter::FusionFilter(const FusionParams& config) : config_(config), step_noise_robot_(config.robot) {
  if (const std::string problem = config_.robot.validate(); !problem.empty()) throw std::invalid_argument(problem);
  if (config_.estimate_wheel_scale)
    step_noise_robot_.noise.slip_variance_m2_per_m = config_.robot.noise.random_slip_variance();
  if (const std::string problem = config_.pixel_noise.validate(); !problem.empty())
    throw std::invalid_argument(problem);
  if (!(config_.history_length_s >= 0.0)) throw std::invalid_argument("history_length_s must be >= 0");
  if (!(config_.time_jump_tolerance_s >= 0.0)) throw std::invalid_argument("time_jump_tolerance_s must be >= 0");
  if (!(config_.accel_noise_mps2 >= 0.0) || !(config_.angular_accel_noise_radps2 >= 0.0))
    throw std::invalid_argument("acceleration noise must be >= 0");
  if (!(config_.initial_yaw_std_rad > 0.0)) throw std::invalid_argument("initial_yaw_std_rad must be positive");
  if (!(config_.time_offset_hold_s >= 0.0) || !std::isfinite(config_.time_offset_hold_s))
    throw std::invalid_argument("time_offset_hold_s must be a finite number of seconds >= 0");
  if (!(config_.min_velocity_interval_s >= 0.0) || !std::isfinite(config_.min_velocity_interval_s))
    throw std::invalid_argument("min_velocity_interval_s must be a finite number of seconds >= 0");
  // NaN compares false everywhere: without this a NaN gate would reject (or pass) every fix unseen.
  if (!std::isfinite(config_.mahalanobis_threshold))
    throw std::invalid_argument("mahalanobis_threshold must be a finite number (<= 0: no gate)");
  if (!std::isfinite(config_.history_length_s) || !std::isfinite(config_.initial_yaw_rad) ||
      !(config_.min_height_variance_m2 >= 0.0) || !(config_.yaw_from_motion_baseline_m >= 0.0) ||
      config_.reinitialize_after_rejections < 0)
    throw std::invalid_argument(
        "history_length_s and initial_yaw_rad must be finite, min_height_variance_m2, yaw_from_motion_baseline_m and "
        "reinitialize_after_rejections >= 0");
}

void FusionFilter::reset() {
  history_.clear();
  recent_odom_.clear();
  newest_odom_t_.reset();
  consecutive_rejections_ = 0;
  yaw_from_motion_pending_ = false;
  yaw_samples_.clear();
  start_track_.reset();
}

void FusionFilter::set_pose(double t, const Pose2D& map_base, const Eigen::Matrix3d& covariance) {
  if (!std::isfinite(t) || !std::isfinite(map_base.x) || !std::isfinite(map_base.y) || !std::isfinite(map_base.yaw))
    throw std::invalid_argument("set_pose: time and pose must be finite");
  if (!covariance.allFinite() || covariance(0, 0) <= 0.0 || covariance(1, 1) <= 0.0 || covariance(2, 2) <= 0.0)
    throw std::invalid_argument("set_pose: the covariance needs positive variances of x, y and yaw");
  const std::vector<Measurement> odometry = odometry_samples();
  Snapshot s = fresh_snapshot(t);
  s.x.head<5>() << map_base.x, map_base.y, wrap_angle(map_base.yaw), 0.0, 0.0;
  s.P.topLeftCorner<3, 3>() = 0.5 * (covariance + covariance.transpose());
  s.P(3, 3) = 0.25;
  s.P(4, 4) = 0.25;
  const Measurement m{Kind::kSetPose, t, map_base, Eigen::Vector3d::Zero(), covariance, false};
  consecutive_rejections_ = 0;
  yaw_from_motion_pending_ = false;  // the caller knows the yaw
  yaw_samples_.clear();
  start_track_.reset();
  restart_history(m, s, odometry);
}

std::optional<Pose2D> FusionFilter::odometry_at(const std::vector<Measurement>& odometry, double t) {
  for (size_t i = 1; i < odometry.size(); ++i) {
    if (odometry[i].t < t) continue;
    const Measurement& a = odometry[i - 1];
    const Measurement& b = odometry[i];
    if (t < a.t) return std::nullopt;
    return b.t > a.t ? detail::interpolate(a.odom, b.odom, (t - a.t) / (b.t - a.t)) : b.odom;
  }
  return std::nullopt;
}

std::vector<double> FusionFilter::odometry_speeds_mps(const std::vector<Measurement>& odometry, double min_interval_s) {
  std::vector<double> speeds;
  size_t ref = 0;
  for (size_t i = 1; i < odometry.size(); ++i) {
    const double dt = odometry[i].t - odometry[ref].t;
    if (!(dt > 0.0) || dt < min_interval_s) continue;
    const Pose2D d = relative(odometry[ref].odom, odometry[i].odom);
    speeds.push_back(std::hypot(d.x, d.y) / dt);
    ref = i;
  }
  return speeds;
}

Eigen::Vector2d FusionFilter::marker_xy(const Pose2D& base) const {
  const Eigen::Vector3d& o = config_.robot.marker_offset_m;
  const double c = std::cos(base.yaw), sn = std::sin(base.yaw);
  return {base.x + c * o.x() - sn * o.y(), base.y + sn * o.x() + c * o.y()};
}

std::optional<FusionFilter::YawFit> FusionFilter::fit_map_odom_yaw(const std::vector<YawSample>& samples) {
  std::vector<char> used(samples.size(), 1);
  std::vector<Eigen::Matrix2d> W(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) W[i] = samples[i].covariance_m2.inverse();
  YawFit fit{0.0, 0.0, Eigen::Vector2d::Zero(), samples.size()};
  // Start: the closed form of the unweighted fit (centred point sets), then Gauss-Newton on
  // (yaw, translation) with each fix's full covariance (a single view is poor along its ray).
  closed_form_yaw_fit(samples, fit);
  for (int round = 0; round < 10; ++round) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (int iteration = 0; iteration < 5; ++iteration) {
      H.setZero();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      const Eigen::Rotation2Dd R(fit.map_odom_yaw);
      for (size_t i = 0; i < samples.size(); ++i) {
        if (!used[i]) continue;
        const Eigen::Vector2d Ro = R * samples[i].odom_marker;
        const Eigen::Vector2d r = samples[i].map_marker - Ro - fit.translation;
        Eigen::Matrix<double, 2, 3> J;  // of the prediction R o + translation
        J << -Ro.y(), 1.0, 0.0, Ro.x(), 0.0, 1.0;
        H += J.transpose() * W[i] * J;
        g += J.transpose() * W[i] * r;
      }
      const Eigen::Vector3d step = H.ldlt().solve(g);
      if (!step.allFinite()) return std::nullopt;
      fit.map_odom_yaw = wrap_angle(fit.map_odom_yaw + step[0]);
      fit.translation += step.tail<2>();
      if (step.cwiseAbs().maxCoeff() < 1e-9) break;
    }
    fit.variance_rad2 = H.inverse()(0, 0);
    // The worst fix beyond chi-square(2) 99.9 %: dropped, and fitted again.
    const size_t worst_i = worst_yaw_outlier(samples, W, used, fit);
    if (worst_i == samples.size()) break;
    used[worst_i] = 0;
    --fit.inliers;
  }
  if (fit.inliers < 3 || 2 * fit.inliers < samples.size() || !std::isfinite(fit.variance_rad2)) return std::nullopt;
  return fit;
}

void FusionFilter::closed_form_yaw_fit(const std::vector<YawSample>& samples, YawFit& fit) {
  Eigen::Vector2d mean_map = Eigen::Vector2d::Zero(), mean_odom = Eigen::Vector2d::Zero();
  for (const YawSample& y : samples) {
    mean_map += y.map_marker / static_cast<double>(samples.size());
    mean_odom += y.odom_marker / static_cast<double>(samples.size());
  }
  double sin_sum = 0.0, cos_sum = 0.0;
  for (const YawSample& y : samples) {
    const Eigen::Vector2d o = y.odom_marker - mean_odom, m = y.map_marker - mean_map;
    sin_sum += o.x() * m.y() - o.y() * m.x();
    cos_sum += o.dot(m);
  }
  fit.map_odom_yaw = std::atan2(sin_sum, cos_sum);
  fit.translation = mean_map - Eigen::Rotation2Dd(fit.map_odom_yaw) * mean_odom;
}

size_t FusionFilter::worst_yaw_outlier(const std::vector<YawSample>& samples, const std::vector<Eigen::Matrix2d>& W,
                                       const std::vector<char>& used, const YawFit& fit) {
  double worst = 13.8;
  size_t worst_i = samples.size();
  const Eigen::Rotation2Dd R(fit.map_odom_yaw);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!used[i]) continue;
    const Eigen::Vector2d r = samples[i].map_marker - R * samples[i].odom_marker - fit.translation;
    if (const double d2 = r.dot(W[i] * r); d2 > worst) {
      worst = d2;
      worst_i = i;
    }
  }
  return worst_i;
}

void FusionFilter::try_yaw_from_motion(const Measurement& fix) {
  if (!yaw_from_motion_pending_ || !(config_.yaw_from_motion_baseline_m > 0.0)) return;
  const std::optional<Pose2D> odom = odometry_at({recent_odom_.begin(), recent_odom_.end()}, fix.t);
  if (!odom) return;
  // Bounded: a robot that stands still for minutes keeps only its newest fixes.
  constexpr size_t kMaxSamples = 400;
  if (yaw_samples_.size() >= kMaxSamples) yaw_samples_.erase(yaw_samples_.begin());
  yaw_samples_.push_back({fix.t, fix.z.head<2>(), marker_xy(*odom), fix.R.topLeftCorner<2, 2>()});
  // The marker must have moved yaw_from_motion_baseline_m in the odometry (fixes arrive out of
  // order, each camera with its own latency and clock: any two of them span the motion).
  double extent_m = 0.0;
  for (const YawSample& y : yaw_samples_)
    extent_m = std::max(extent_m, (y.odom_marker - yaw_samples_.front().odom_marker).norm());
  constexpr size_t kMinSamples = 5;
  if (extent_m < config_.yaw_from_motion_baseline_m || yaw_samples_.size() < kMinSamples) return;
  const std::optional<YawFit> fit = fit_map_odom_yaw(yaw_samples_);
  if (!fit) {
    // Most fixes disagree with any one rotation (the robot carried off, a camera far off): start over.
    yaw_samples_.assign(1, yaw_samples_.back());
    return;
  }
  const double yaw = wrap_angle(fit->map_odom_yaw + odom->yaw);
  // The fit's variance, floored: the fixes share each camera's time offset error, so they are not
  // independent samples of the direction.
  const double var_yaw = fit->variance_rad2 + 1e-4;
  restart_from_fix(fix, yaw, var_yaw, {recent_odom_.begin(), recent_odom_.end()});
  yaw_from_motion_pending_ = false;
  yaw_samples_.clear();
  start_track_.reset();
  ++stats_.yaw_initializations;
}

std::optional<FusionFilter::Measurement> FusionFilter::track_start_fix(const Measurement& fix) {
  const std::vector<Measurement> odometry = odometry_samples();
  if (odometry.empty()) {
    start_track_.reset();  // no odometry: nothing says how far the marker went
    return fix;
  }
  // The odometry's newest speed (a re-seed newer than every sample keeps only one: the track's).
  double speed_mps = start_track_ ? start_track_->speed_mps : 0.0;
  if (const std::vector<double> speeds = odometry_speeds_mps(odometry, config_.min_velocity_interval_s);
      !speeds.empty())
    speed_mps = speeds.back();
  // A fix newer (or older) than the odometry: the nearest sample, and the marker's motion beyond it
  // at that speed counted into the track's noise below.
  std::optional<Pose2D> odom = odometry_at(odometry, fix.t);
  double beyond_m = 0.0;
  if (!odom) {
    const bool after = fix.t >= odometry.back().t;
    odom = after ? odometry.back().odom : odometry.front().odom;
    beyond_m = speed_mps * (after ? fix.t - odometry.back().t : odometry.front().t - fix.t);
  }
  StartTrack here{fix.t, fix.z.head<2>(), marker_xy(*odom), fix.R.topLeftCorner<2, 2>(), beyond_m, speed_mps};
  if (start_track_) {
    // The marker's step since the track's last fix: the odometry's, turned into map by the yaw the
    // fixes so far give, when they give it; its direction error (and the motion beyond the odometry)
    // is the noise. Without a yaw only the step's length is known, and the track lags the robot.
    const Eigen::Vector2d odom_step = here.odom_marker - start_track_->odom_marker;
    const StartStep step = start_track_step(odom_step, fix);
    const double moved_m = odom_step.norm() * step.direction_sd + beyond_m + start_track_->beyond_m;
    const Eigen::Matrix2d P = start_track_->covariance_m2 + moved_m * moved_m * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d S = P + here.covariance_m2;
    const Eigen::Vector2d predicted = start_track_->map_marker + step.map_m;
    const Eigen::Vector2d r = here.map_marker - predicted;
    if (r.dot(S.ldlt().solve(r)) <= 13.8) {
      const Eigen::Matrix2d K = P * S.inverse();
      here.map_marker = predicted + K * r;
      const Eigen::Matrix2d cov = (Eigen::Matrix2d::Identity() - K) * P;
      here.covariance_m2 = 0.5 * (cov + cov.transpose());
    } else {
      // One view off (a blob half hidden, another camera's time offset): dropped, the track kept.
      // A run of them means the track is what is wrong (the robot carried off): start over there.
      const int limit = std::max(1, config_.reinitialize_after_rejections);
      if (++start_track_->rejections < limit) return std::nullopt;
    }
  }
  start_track_ = here;
  Measurement out = fix;
  out.z.head<2>() = here.map_marker;
  out.R.topLeftCorner<2, 2>() = here.covariance_m2;
  out.R.block<2, 1>(0, 2).setZero();
  out.R.block<1, 2>(2, 0).setZero();
  return out;
}

FusionFilter::StartStep FusionFilter::start_track_step(const Eigen::Vector2d& odom_step, const Measurement& fix) const {
  // Up to about 17 degrees the step turned by the provisional yaw beats not moving the track at all.
  constexpr double kMaxYawVarianceRad2 = 0.09;
  StartStep step{Eigen::Vector2d::Zero(), 1.0};
  if (odom_step.norm() < 1e-4 || yaw_samples_.size() < 4) return step;
  // The fixes before this one: the fix itself must not predict itself.
  std::vector<YawSample> before = yaw_samples_;
  if (before.back().t == fix.t && before.back().map_marker == fix.z.head<2>()) before.pop_back();
  const std::optional<YawFit> yaw = fit_map_odom_yaw(before);
  if (!yaw || !(yaw->variance_rad2 < kMaxYawVarianceRad2)) return step;
  step.map_m = Eigen::Rotation2Dd(yaw->map_odom_yaw) * odom_step;
  step.direction_sd = std::sqrt(yaw->variance_rad2);
  return step;
}

void FusionFilter::restart_from_fix(const Measurement& fix, double yaw, double var_yaw,
                                    const std::vector<Measurement>& odometry) {
  Snapshot s;
  initialize_from_fix(fix, yaw, var_yaw, s);
  restart_history(fix, s, odometry);
  consecutive_rejections_ = 0;
}

std::vector<FusionFilter::Measurement> FusionFilter::odometry_samples() const {
  if (!initialized()) return {recent_odom_.begin(), recent_odom_.end()};
  std::vector<Measurement> samples;
  const auto& base_odom = history_.front().after.last_odom;
  if (history_.front().m.kind != Kind::kOdometry && base_odom) samples.push_back(*base_odom);
  for (const Entry& e : history_)
    if (e.m.kind == Kind::kOdometry && (samples.empty() || e.m.t >= samples.back().t)) samples.push_back(e.m);
  return samples;
}

void FusionFilter::restart_history(const Measurement& m, Snapshot s, const std::vector<Measurement>& odometry) {
  const Measurement* before = nullptr;
  const Measurement* after = nullptr;
  for (const Measurement& o : odometry) {
    if (o.t <= s.t) {
      before = &o;
    } else {
      after = &o;
      break;
    }
  }
  if (before && after) {
    // The usual case for a fix: it is late, odometry after it has arrived already.
    Measurement at_t = *before;
    at_t.t = s.t;
    at_t.odom = detail::interpolate(before->odom, after->odom, (s.t - before->t) / (after->t - before->t));
    s.last_odom = at_t;
    s.velocity_ref = *before;
    s.odom_ref = at_t.odom;
  } else if (before) {
    s.last_odom = *before;
    s.velocity_ref = *before;
    s.odom_ref = before->odom;
  } else {
    s.last_odom.reset();  // the first later sample becomes the reference
    s.velocity_ref.reset();
    s.odom_ref = Pose2D{};
  }
  history_.clear();
  history_.push_back({m, s});
  for (const Measurement& o : odometry)
    if (o.t > s.t) insert(o);
}

bool FusionFilter::check_clock(double now_s) {
  bool jumped = false;
  if (last_clock_ && now_s < *last_clock_ - config_.time_jump_tolerance_s) {
    reset();
    ++stats_.resets;
    stats_.last_warning = "clock jumped back by " + std::to_string(*last_clock_ - now_s) + " s: filter reset";
    jumped = true;
  }
  last_clock_ = now_s;
  return jumped;
}

bool FusionFilter::add_odometry(double t, const Pose2D& odom_base) {
  if (!std::isfinite(t) || !std::isfinite(odom_base.x) || !std::isfinite(odom_base.y) || !std::isfinite(odom_base.yaw))
    return false;
  ++stats_.odometry_samples;
  bool used = true;
  if (newest_odom_t_ && t < *newest_odom_t_ - config_.time_jump_tolerance_s) {
    const double back = *newest_odom_t_ - t;
    reset();
    ++stats_.resets;
    stats_.last_warning = "odometry time jumped back by " + std::to_string(back) + " s: filter reset";
    used = false;
  }
  newest_odom_t_ = std::max(newest_odom_t_.value_or(t), t);
  Measurement m{Kind::kOdometry, t, odom_base, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), false};
  auto it = std::upper_bound(recent_odom_.begin(), recent_odom_.end(), t,
                             [](double ti, const Measurement& o) { return ti < o.t; });
  recent_odom_.insert(it, m);
  const double cutoff = recent_odom_.back().t - config_.history_length_s;
  while (recent_odom_.size() > 2 && recent_odom_[1].t < cutoff) recent_odom_.pop_front();
  if (!initialized()) return used;
  return insert(m) != FixResult::kRejectedTooOld && used;
}

FusionFilter::FixResult FusionFilter::add_position_fix(double t, const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                                       bool use_z) {
  ++stats_.fixes_received;
  use_z = use_z && R(2, 2) >= config_.min_height_variance_m2;
  if (!std::isfinite(t) || !p.allFinite() || !finite_psd(R.topLeftCorner<2, 2>()) || !R.allFinite()) {
    ++stats_.fixes_rejected_invalid;
    stats_.last_warning = "position fix with a non-finite value or a covariance that is not positive definite: dropped";
    return FixResult::kRejectedInvalid;
  }
  Measurement m{Kind::kPosition, t, Pose2D{}, p, 0.5 * (R + R.transpose()), use_z};
  FixResult result;
  if (!initialized()) {
    result = start_from_first_fix(m);
  } else if (yaw_from_motion_pending_ && config_.yaw_from_motion_baseline_m > 0.0) {
    result = reseed_while_yaw_unknown(m);
  } else {
    result = insert_gated_fix(m);
  }
  switch (result) {
    case FixResult::kAccepted:
    case FixResult::kInitialized:
      ++stats_.fixes_accepted;
      break;
    case FixResult::kRejectedOutlier:
      ++stats_.fixes_rejected_outlier;
      break;
    case FixResult::kRejectedTooOld:
      ++stats_.fixes_rejected_too_old;
      stats_.last_warning = "position fix older than the history (history_length_s): dropped";
      break;
    case FixResult::kRejectedInvalid:
      ++stats_.fixes_rejected_invalid;
      break;
  }
  return result;
}

FusionFilter::FixResult FusionFilter::start_from_first_fix(const Measurement& m) {
  restart_from_fix(m, config_.initial_yaw_rad, config_.initial_yaw_std_rad * config_.initial_yaw_std_rad,
                   odometry_samples());
  yaw_from_motion_pending_ = true;
  yaw_samples_.clear();
  start_track_.reset();
  track_start_fix(m);
  try_yaw_from_motion(m);
  return FixResult::kInitialized;
}

FusionFilter::FixResult FusionFilter::reseed_while_yaw_unknown(const Measurement& m) {
  // Yaw still unknown: an EKF update with a wrong yaw would make that yaw confident and steer
  // the odometry off. Until the motion gives the yaw, each fix, combined with the fixes before it
  // (track_start_fix: a single view is poor along its ray), re-seeds the position (the yaw kept is
  // the guess plus the odometry's rotation; no update has touched it) and the odometry only
  // bridges the gaps between fixes.
  const uint64_t before = stats_.yaw_initializations;
  try_yaw_from_motion(m);  // from the raw fixes: from the track's, the shared offset ended 13 ms off (replay)
  if (stats_.yaw_initializations != before) return FixResult::kInitialized;
  const auto tracked = track_start_fix(m);
  if (!tracked) return FixResult::kRejectedOutlier;
  const double yaw = history_.back().after.x[2];
  restart_from_fix(*tracked, yaw, config_.initial_yaw_std_rad * config_.initial_yaw_std_rad, odometry_samples());
  return FixResult::kAccepted;
}

FusionFilter::FixResult FusionFilter::insert_gated_fix(const Measurement& m) {
  const FixResult result = insert(m);
  if (result == FixResult::kAccepted) consecutive_rejections_ = 0;
  if (result == FixResult::kRejectedOutlier && config_.reinitialize_after_rejections > 0 &&
      ++consecutive_rejections_ >= config_.reinitialize_after_rejections) {
    // Every recent fix disagrees with the state: the state is what is wrong (a first fix through a
    // stale calibration, a robot carried away). Restart from the fix, keeping what yaw we know.
    restart_keeping_yaw_estimate(m);
    stats_.last_warning = std::to_string(config_.reinitialize_after_rejections) +
                          " fixes in a row failed the gate: position re-initialized from the newest fix";
    return FixResult::kInitialized;
  }
  return result;
}

void FusionFilter::restart_keeping_yaw_estimate(const Measurement& fix) {
  const Snapshot& newest = history_.back().after;
  const double var_yaw = std::max(newest.P(2, 2), config_.initial_yaw_std_rad * config_.initial_yaw_std_rad);
  restart_from_fix(fix, newest.x[2], var_yaw, odometry_samples());
  yaw_from_motion_pending_ = true;  // the yaw may be what was wrong
  start_track_.reset();
  ++stats_.reinitializations;
}

FusionFilter::FixResult FusionFilter::add_yaw_fix(double t, double yaw, double var) {
  ++stats_.fixes_received;
  if (!std::isfinite(t) || !std::isfinite(yaw) || !(var > 0.0) || !std::isfinite(var) || !initialized()) {
    ++stats_.fixes_rejected_invalid;
    stats_.last_warning = initialized() ? "yaw fix with a non-finite value or variance <= 0: dropped"
                                        : "yaw fix before the filter is initialized (no position yet): dropped";
    return FixResult::kRejectedInvalid;
  }
  Measurement m{Kind::kYaw, t, Pose2D{}, Eigen::Vector3d(yaw, 0, 0), Eigen::Matrix3d::Zero(), false};
  m.R(0, 0) = var;
  const FixResult result = insert(m);
  if (result == FixResult::kAccepted) ++stats_.fixes_accepted;
  if (result == FixResult::kRejectedOutlier) ++stats_.fixes_rejected_outlier;
  if (result == FixResult::kRejectedTooOld) ++stats_.fixes_rejected_too_old;
  return result;
}

void FusionFilter::initialize_from_fix(const Measurement& m, double initial_yaw, double var_yaw, Snapshot& s) const {
  const Eigen::Vector3d& o = config_.robot.marker_offset_m;
  const double yaw = wrap_angle(initial_yaw);
  const double c = std::cos(yaw), sn = std::sin(yaw);
  s = fresh_snapshot(m.t);
  // Started from a camera fix (not an operator's pose): its position error must not become an offset.
  s.hold_offsets_until_t = m.t + config_.time_offset_hold_s;
  s.x.head<5>() << m.z.x() - (c * o.x() - sn * o.y()), m.z.y() - (sn * o.x() + c * o.y()), yaw, 0.0, 0.0;
  const Eigen::Vector2d J(sn * o.x() + c * o.y(), -c * o.x() + sn * o.y());  // d(base xy)/d(yaw)
  s.P.topLeftCorner<2, 2>() = m.R.topLeftCorner<2, 2>() + var_yaw * J * J.transpose();
  s.P.block<2, 1>(0, 2) = var_yaw * J;
  s.P.block<1, 2>(2, 0) = var_yaw * J.transpose();
  s.P(2, 2) = var_yaw;
  s.P(3, 3) = 0.25;
  s.P(4, 4) = 0.25;
}

FusionFilter::FixResult FusionFilter::insert(const Measurement& m) {
  // First entry with a time after m: m goes before it (equal times keep arrival order).
  auto it = std::upper_bound(history_.begin(), history_.end(), m.t, [](double t, const Entry& e) { return t < e.m.t; });
  if (it == history_.begin()) return FixResult::kRejectedTooOld;
  const size_t index = static_cast<size_t>(it - history_.begin());
  // The measurements since the odometry sample before m were applied past the newest odometry, by
  // extrapolation (the wheel driver stalled): they are re-applied with m, between the samples around
  // them, as a visual-inertial filter waits for the IMU to cover a frame. Extrapolated once and
  // kept, they left every offset ~14 ms off in an offline run at 0.16 m/s with a stalling driver.
  size_t replay_from = index;
  if (m.kind == Kind::kOdometry)
    while (replay_from > 1 && history_[replay_from - 1].m.kind != Kind::kOdometry) --replay_from;
  if (index < history_.size()) ++stats_.late_measurements;
  FixResult result = FixResult::kAccepted;
  last_innovation_ = Innovation{};
  Snapshot s = history_[replay_from - 1].after;
  history_.insert(history_.begin() + static_cast<long>(index), Entry{m, s});
  for (size_t j = replay_from; j < history_.size(); ++j) {
    const FixResult r = apply(history_[j].m, s, j + 1, j == index ? &last_innovation_ : nullptr);
    if (j == index) result = r;
    history_[j].after = s;
  }
  if (m.kind != Kind::kOdometry) stats_.last_mahalanobis = last_innovation_.mahalanobis;
  prune();
  return result;
}

void FusionFilter::prune() {
  const double cutoff = history_.back().m.t - config_.history_length_s;
  while (history_.size() > 1 && history_[1].m.t < cutoff) history_.pop_front();
}

int FusionFilter::add_camera(const CameraModel& model, const TimeOffsetParams& timing) {
  if (model.camera.width() <= 0 || model.camera.height() <= 0 || !(model.camera.fx() > 0.0) ||
      !(model.camera.fy() > 0.0))
    throw std::invalid_argument("camera '" + model.name + "': needs a calibrated camera (size > 0, fx, fy > 0)");
  if (!model.T_map_camera.matrix().allFinite())
    throw std::invalid_argument("camera '" + model.name + "': T_map_camera is not finite");
  const int existing = camera_index(model.name);
  if (existing >= 0) {
    cameras_[static_cast<size_t>(existing)].model = model;
    return existing;
  }
  if (const std::string problem = timing.validate(); !problem.empty()) throw std::invalid_argument(problem);
  cameras_.push_back({model, timing, StampJitterEstimator(timing), PixelNoiseScaleEstimator(config_.pixel_noise), {}});
  // Every state gains the new camera's offset, at its start value.
  const double variance = timing.initial_std_s * timing.initial_std_s;
  for (Entry& e : history_) {
    const long dim = e.after.x.size();
    e.after.x.conservativeResize(dim + 1);
    e.after.x[dim] = timing.initial_offset_s;
    e.after.P.conservativeResize(dim + 1, dim + 1);
    e.after.P.row(dim).setZero();
    e.after.P.col(dim).setZero();
    e.after.P(dim, dim) = variance;
  }
  return static_cast<int>(cameras_.size()) - 1;
}

std::optional<Eigen::Vector2d> FusionFilter::predicted_pixel(int index) const {
  if (!initialized()) return std::nullopt;
  const Vector5d& x = state();
  const auto p =
      project_marker(cameras_.at(static_cast<size_t>(index)).model, config_.robot.marker_offset_m, x[0], x[1], x[2]);
  if (!p) return std::nullopt;
  return p->pixel;
}

int FusionFilter::camera_index(const std::string& name) const {
  for (size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i].model.name == name) return static_cast<int>(i);
  return -1;
}

std::optional<FusionFilter::Measurement> FusionFilter::single_view_fix(int camera, double t,
                                                                       const Eigen::Vector2d& pixel,
                                                                       const Eigen::Matrix2d& covariance_px2) const {
  const CameraModel& model = cameras_.at(static_cast<size_t>(camera)).model;
  // The sphere's centroid offset at the marker's distance: close enough for a start-up fix.
  const Eigen::Matrix2d cov_px2 = cameras_.at(static_cast<size_t>(camera)).noise.scale() * covariance_px2;
  auto fix = marker_from_single_view(model, pixel, cov_px2, config_.robot.marker_offset_m.z());
  if (!fix) return std::nullopt;
  if (model.marker_radius_m > 0.0) {
    const Eigen::Vector3d p_camera = model.T_map_camera.inverse() * fix->p_map;
    const Eigen::Vector2d offset = geometry::sphere_centroid_offset_px(model.camera, p_camera, model.marker_radius_m);
    if (const auto corrected =
            marker_from_single_view(model, pixel - offset, cov_px2, config_.robot.marker_offset_m.z()))
      fix = corrected;
  }
  // The fix stands at stamp - offset, but the offset is known only to its sd: the marker moved by
  // up to speed x sd meanwhile, in a direction unknown while the yaw is (the odometry's speed, any
  // direction). Without this a start from a camera 40 ms off left the whole filter 40 ms off.
  const std::vector<Measurement> odometry = odometry_samples();
  double speed_mps = 0.0;
  for (double v : odometry_speeds_mps(odometry, std::max(1e-6, config_.min_velocity_interval_s)))
    speed_mps = std::max(speed_mps, v);
  const double spread_m = speed_mps * time_offset_std_s(camera);
  Eigen::Matrix3d cov = fix->cov_m2;
  cov.topLeftCorner<2, 2>() += spread_m * spread_m * Eigen::Matrix2d::Identity();
  return Measurement{Kind::kPosition, t, Pose2D{}, fix->p_map, cov, false};
}

FusionFilter::FixResult FusionFilter::add_camera_observation(int index, double stamp_s, const Eigen::Vector2d& pixel,
                                                             const Eigen::Matrix2d& covariance_px2) {
  if (index < 0 || index >= num_cameras()) throw std::out_of_range("add_camera_observation: unknown camera index");
  CameraEntry& camera = cameras_[static_cast<size_t>(index)];
  ++camera.stats.received;
  if (!std::isfinite(stamp_s) || !pixel.allFinite() || !finite_psd(covariance_px2)) {
    ++camera.stats.rejected_invalid;
    stats_.last_warning =
        "camera '" + camera.model.name + "': observation with a non-finite value or a bad covariance: dropped";
    return FixResult::kRejectedInvalid;
  }
  const double offset_s = time_offset_s(index);
  const double t = stamp_s - offset_s;  // the exposure instant, as far as we know it
  if (!initialized() || (yaw_from_motion_pending_ && config_.yaw_from_motion_baseline_m > 0.0))
    return add_single_view_fix(index, t, pixel, covariance_px2);
  Measurement m{Kind::kProjection,       t,     Pose2D{}, Eigen::Vector3d(pixel.x(), pixel.y(), 0.0),
                Eigen::Matrix3d::Zero(), false, index,    offset_s};
  m.R.topLeftCorner<2, 2>() = 0.5 * (covariance_px2 + covariance_px2.transpose());
  FixResult result = insert(m);
  camera.stats.last_mahalanobis = last_innovation_.mahalanobis;
  if (last_innovation_.projected && result != FixResult::kRejectedInvalid && result != FixResult::kRejectedTooOld) {
    camera.jitter.update(last_innovation_.r_px, last_innovation_.S_px2, last_innovation_.u_px_per_s);
    camera.noise.update(last_innovation_.r_px, last_innovation_.S_state_px2, last_innovation_.R_detector_px2,
                        last_innovation_.u_px_per_s);
  }
  switch (result) {
    case FixResult::kAccepted:
      ++camera.stats.accepted;
      consecutive_rejections_ = 0;
      break;
    case FixResult::kRejectedOutlier:
      ++camera.stats.rejected_outlier;
      if (config_.reinitialize_after_rejections > 0 &&
          ++consecutive_rejections_ >= config_.reinitialize_after_rejections &&
          restart_from_view(index, t, pixel, covariance_px2))
        result = FixResult::kInitialized;
      break;
    case FixResult::kRejectedTooOld:
      ++camera.stats.rejected_too_old;
      break;
    case FixResult::kRejectedInvalid:
      ++camera.stats.rejected_invalid;
      stats_.last_warning =
          "camera '" + camera.model.name + "': the marker predicted behind the camera: observation dropped";
      break;
    case FixResult::kInitialized:
      ++camera.stats.accepted;
      break;
  }
  return result;
}

FusionFilter::FixResult FusionFilter::add_single_view_fix(int index, double t, const Eigen::Vector2d& pixel,
                                                          const Eigen::Matrix2d& covariance_px2) {
  CameraEntry& camera = cameras_[static_cast<size_t>(index)];
  // Start-up rules work on position fixes: give them this view's ray at the marker's height.
  const auto fix = single_view_fix(index, t, pixel, covariance_px2);
  if (!fix) {
    ++camera.stats.rejected_invalid;
    return FixResult::kRejectedInvalid;
  }
  const FixResult result = add_position_fix(t, fix->z, fix->R, false);
  if (result == FixResult::kAccepted || result == FixResult::kInitialized) ++camera.stats.accepted;
  if (result == FixResult::kRejectedOutlier) ++camera.stats.rejected_outlier;
  if (result == FixResult::kRejectedTooOld) ++camera.stats.rejected_too_old;
  if (result == FixResult::kRejectedInvalid) ++camera.stats.rejected_invalid;
  return result;
}

bool FusionFilter::restart_from_view(int index, double t, const Eigen::Vector2d& pixel,
                                     const Eigen::Matrix2d& covariance_px2) {
  const auto fix = single_view_fix(index, t, pixel, covariance_px2);
  if (!fix) return false;
  restart_keeping_yaw_estimate(*fix);
  stats_.last_warning = std::to_string(config_.reinitialize_after_rejections) +
                        " camera observations in a row failed the gate: position re-initialized from camera '" +
                        cameras_[static_cast<size_t>(index)].model.name + "'";
  return true;
}

double FusionFilter::time() const {
  if (!initialized()) throw std::logic_error("FusionFilter: not initialized (no fix or set_pose yet)");
  return history_.back().after.t;
}
Vector5d FusionFilter::state() const {
  if (!initialized()) throw std::logic_error("FusionFilter: not initialized (no fix or set_pose yet)");
  return history_.back().after.x.head<5>();
}
Eigen::Vector2d FusionFilter::wheel_scale_errors() const {
  if (!initialized()) return Eigen::Vector2d::Zero();
  return history_.back().after.x.segment<2>(kScaleLeft);
}
Eigen::Matrix2d FusionFilter::wheel_scale_covariance() const {
  if (!initialized())
    return std::pow(config_.estimate_wheel_scale ? config_.robot.noise.scale_std : 0.0, 2) *
           Eigen::Matrix2d::Identity();
  return history_.back().after.P.block<2, 2>(kScaleLeft, kScaleLeft);
}
Matrix5d FusionFilter::covariance() const {
  if (!initialized()) throw std::logic_error("FusionFilter: not initialized (no fix or set_pose yet)");
  return history_.back().after.P.topLeftCorner<5, 5>();
}

double FusionFilter::time_offset_s(int index) const {
  const CameraEntry& camera = cameras_.at(static_cast<size_t>(index));
  if (!initialized()) return camera.timing.initial_offset_s;
  return history_.back().after.x[kFirstOffset + index];
}

double FusionFilter::time_offset_std_s(int index) const {
  const CameraEntry& camera = cameras_.at(static_cast<size_t>(index));
  if (!initialized()) return camera.timing.initial_std_s;
  return std::sqrt(history_.back().after.P(kFirstOffset + index, kFirstOffset + index));
}

Pose2D FusionFilter::map_base() const {
  const Vector5d& x = state();
  return {x[0], x[1], x[2]};
}
Eigen::Matrix3d FusionFilter::pose_covariance() const { return covariance().topLeftCorner<3, 3>(); }
Pose2D FusionFilter::odom_base() const {
  if (!initialized()) throw std::logic_error("FusionFilter: not initialized (no fix or set_pose yet)");
  return history_.back().after.odom_ref;
}
Pose2D FusionFilter::map_odom() const { return compose(map_base(), inverse(odom_base())); }

}  // namespace mcl::motion
