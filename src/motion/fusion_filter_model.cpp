// FusionFilter's maths on one snapshot: the odometry step with the wheel scales (predict), the
// gated Kalman update of a fix, a yaw or a camera's projection (correct), and the time offsets'
// random walk. The history that calls them is in fusion_filter.cpp.
#include "multicam_localization/motion/fusion_filter.hpp"

#include "fusion_filter_internal.hpp"
#include "multicam_localization/geometry/triangulation.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

namespace mcl::motion {

Pose2D FusionFilter::scaled_step(const Snapshot& s, const Pose2D& step, Eigen::Matrix<double, 3, 2>* J_scale) const {
  // The wheel travels behind the step, each lengthened by its scale error; the extra travel goes
  // along the chord's direction.
  const double L = config_.robot.axle_length_m;
  const Eigen::Vector2d d = detail::wheel_travels_m(step, L);
  const double d_left = d.x(), d_right = d.y();
  const double ch = std::cos(0.5 * step.yaw), sh = std::sin(0.5 * step.yaw);
  if (J_scale)
    *J_scale << 0.5 * d_left * ch, 0.5 * d_right * ch, 0.5 * d_left * sh, 0.5 * d_right * sh, -d_left / L, d_right / L;
  const double extra_m = 0.5 * (s.x[kScaleLeft] * d_left + s.x[kScaleRight] * d_right);
  const double extra_yaw = (s.x[kScaleRight] * d_right - s.x[kScaleLeft] * d_left) / L;
  return {step.x + extra_m * ch, step.y + extra_m * sh, step.yaw + extra_yaw};
}

void FusionFilter::apply_step(Snapshot& s, const Pose2D& measured_step, double dt) const {
  const double yaw = s.x[2];
  const double c = std::cos(yaw), sn = std::sin(yaw);
  const long dim = s.x.size();
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  G.topLeftCorner<2, 2>() << c, -sn, sn, c;
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(dim, dim);
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(dim, dim);
  Pose2D step = measured_step;
  const double L = config_.robot.axle_length_m;
  if (dt > 0.0) {  // extrapolation at constant (v, w): the step depends on them (already scaled)
    F(0, 3) = c * dt;
    F(1, 3) = sn * dt;
    F(2, 4) = dt;
    Q(3, 3) = config_.accel_noise_mps2 * config_.accel_noise_mps2 * dt;
    Q(4, 4) = config_.angular_accel_noise_radps2 * config_.angular_accel_noise_radps2 * dt;
  } else if (config_.estimate_wheel_scale) {  // an odometry step: its wheel travels, scaled
    Eigen::Matrix<double, 3, 2> J_scale;
    step = scaled_step(s, measured_step, &J_scale);
    F.block<3, 2>(0, kScaleLeft) = G * J_scale;
    const double q = config_.robot.noise.scale_random_walk_per_sqrt_m;
    const Eigen::Vector2d d = detail::wheel_travels_m(measured_step, L);
    Q(kScaleLeft, kScaleLeft) = q * q * std::abs(d.x());
    Q(kScaleRight, kScaleRight) = q * q * std::abs(d.y());
  }
  F(0, 2) = -sn * step.x - c * step.y;
  F(1, 2) = c * step.x - sn * step.y;
  // Wheel noise of the step, from the wheel travels that produce it.
  const Eigen::Vector2d travels = detail::wheel_travels_m(step, L);
  const Eigen::Matrix3d Qs = step_covariance(step_noise_robot_, travels.x(), travels.y()) +
                             config_.min_step_variance_m2 * Eigen::Matrix3d::Identity();
  Q.topLeftCorner<3, 3>() += G * Qs * G.transpose();
  s.P = F * s.P * F.transpose() + Q;
  s.x[0] += c * step.x - sn * step.y;
  s.x[1] += sn * step.x + c * step.y;
  s.x[2] = wrap_angle(yaw + step.yaw);
}

bool FusionFilter::measure_velocity(Snapshot& s, const Measurement& from, const Measurement& to) const {
  const double dt = to.t - from.t;
  if (!(dt > 0.0) || dt < config_.min_velocity_interval_s) return false;
  const Pose2D measured = relative(from.odom, to.odom);
  const Pose2D d = config_.estimate_wheel_scale ? scaled_step(s, measured, nullptr) : measured;
  const Eigen::Vector2d travels = detail::wheel_travels_m(d, config_.robot.axle_length_m);
  const Eigen::Matrix3d Qd = step_covariance(step_noise_robot_, travels.x(), travels.y());
  s.x[3] = d.x / dt;
  s.x[4] = d.yaw / dt;
  s.P.middleRows(3, 2).setZero();
  s.P.middleCols(3, 2).setZero();
  s.P(3, 3) = Qd(0, 0) / (dt * dt) + 1e-6;
  s.P(4, 4) = Qd(2, 2) / (dt * dt) + 1e-6;
  return true;
}

void FusionFilter::predict_to(Snapshot& s, double t, size_t next_index) const {
  if (t <= s.t) return;
  diffuse_offsets(s, t - s.t);
  // A later odometry sample already in the history: interpolate the odometry at t.
  const Measurement* next = nullptr;
  for (size_t j = next_index; j < history_.size(); ++j) {
    if (history_[j].m.kind == Kind::kOdometry) {
      next = &history_[j].m;
      break;
    }
  }
  if (next && s.last_odom && next->t > s.last_odom->t) {
    const double alpha = std::clamp((t - s.last_odom->t) / (next->t - s.last_odom->t), 0.0, 1.0);
    const Pose2D odom_t = detail::interpolate(s.last_odom->odom, next->odom, alpha);
    apply_step(s, relative(s.odom_ref, odom_t), 0.0);
    s.odom_ref = odom_t;
    // (v, w) at t: over the odometry interval around t, not the one before it, which lags by half an
    // interval (a stalled driver's by 50 ms and more).
    if (s.velocity_ref) measure_velocity(s, *s.velocity_ref, *next);
  } else {
    const double dt = t - s.t;
    const Pose2D step = integrate_arc(Pose2D{}, s.x[3] * dt, s.x[4] * dt);
    apply_step(s, step, dt);
    s.odom_ref = compose(s.odom_ref, step);
  }
  s.t = t;
}

FusionFilter::FixResult FusionFilter::apply(const Measurement& m, Snapshot& s, size_t next_index,
                                            Innovation* innovation) const {
  if (m.kind == Kind::kOdometry) return apply_odometry(m, s);
  predict_to(s, m.t, next_index);
  if (m.kind == Kind::kSetPose) {
    s.x.head<3>() << m.odom.x, m.odom.y, wrap_angle(m.odom.yaw);
    s.P.topRows(3).setZero();
    s.P.leftCols(3).setZero();
    s.P.topLeftCorner<3, 3>() = m.R;
    return FixResult::kAccepted;
  }

  const int n = m.kind == Kind::kYaw ? 1 : (m.use_z && m.kind == Kind::kPosition ? 3 : 2);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, s.x.size());
  Eigen::VectorXd r(n);
  Eigen::MatrixXd R(n, n);
  Innovation local;
  Innovation& seen = innovation ? *innovation : local;
  if (m.kind == Kind::kProjection) {
    if (!linearize_projection(m, s, H, r, R, seen)) return FixResult::kRejectedInvalid;
  } else if (m.kind == Kind::kYaw) {
    H(0, 2) = 1.0;
    r[0] = wrap_angle(m.z[0] - s.x[2]);
    R(0, 0) = m.R(0, 0);
  } else {
    linearize_position(m, s, n, H, r, R);
  }
  return gated_update(m, s, H, r, R, seen);
}

FusionFilter::FixResult FusionFilter::apply_odometry(const Measurement& m, Snapshot& s) const {
  if (!s.last_odom) {
    // Initialized (fix or set_pose) before any odometry: this sample is the reference, not a step.
    s.last_odom = m;
    s.velocity_ref = m;
    s.odom_ref = m.odom;
    s.t = std::max(s.t, m.t);
    return FixResult::kAccepted;
  }
  apply_step(s, relative(s.odom_ref, m.odom), 0.0);
  if (!s.velocity_ref || s.velocity_ref->t > m.t) s.velocity_ref = s.last_odom;
  if (measure_velocity(s, *s.velocity_ref, m)) s.velocity_ref = m;
  s.last_odom = m;
  s.odom_ref = m.odom;
  if (m.t > s.t) diffuse_offsets(s, m.t - s.t);
  s.t = std::max(s.t, m.t);
  return FixResult::kAccepted;
}

void FusionFilter::linearize_position(const Measurement& m, const Snapshot& s, int n, Eigen::MatrixXd& H,
                                      Eigen::VectorXd& r, Eigen::MatrixXd& R) const {
  const Eigen::Vector3d& o = config_.robot.marker_offset_m;
  const double c = std::cos(s.x[2]), sn = std::sin(s.x[2]);
  const Eigen::Vector3d h(s.x[0] + c * o.x() - sn * o.y(), s.x[1] + sn * o.x() + c * o.y(), o.z());
  H(0, 0) = 1.0;
  H(1, 1) = 1.0;
  H(0, 2) = -sn * o.x() - c * o.y();
  H(1, 2) = c * o.x() - sn * o.y();
  r = (m.z - h).head(n);
  R = m.R.topLeftCorner(n, n);
}

FusionFilter::FixResult FusionFilter::gated_update(const Measurement& m, Snapshot& s, const Eigen::MatrixXd& H,
                                                   const Eigen::VectorXd& r, const Eigen::MatrixXd& R,
                                                   Innovation& seen) const {
  const Eigen::MatrixXd S = H * s.P * H.transpose() + R;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  const double d2 = r.dot(ldlt.solve(r));
  const double d = std::sqrt(std::max(0.0, d2));
  seen.mahalanobis = d;
  if (config_.mahalanobis_threshold > 0.0 && !(d <= config_.mahalanobis_threshold)) return FixResult::kRejectedOutlier;
  Eigen::MatrixXd K = ldlt.solve(H * s.P).transpose();  // P H^T S^-1 (S, P symmetric)
  if (m.t < s.hold_offsets_until_t) hold_offsets(K);
  s.x += K * r;
  s.x[2] = wrap_angle(s.x[2]);
  const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(s.x.size(), s.x.size()) - K * H;
  s.P = IKH * s.P * IKH.transpose() + K * R * K.transpose();  // Joseph form
  s.P = 0.5 * (s.P + s.P.transpose());
  return FixResult::kAccepted;
}

bool FusionFilter::linearize_projection(const Measurement& m, const Snapshot& s, Eigen::MatrixXd& H, Eigen::VectorXd& r,
                                        Eigen::MatrixXd& R, Innovation& innovation) const {
  const CameraEntry& camera = cameras_.at(static_cast<size_t>(m.camera));
  const Eigen::Vector3d& o = config_.robot.marker_offset_m;
  const auto projection = project_marker(camera.model, o, s.x[0], s.x[1], s.x[2]);
  if (!projection) return false;
  // The marker's image velocity: the exposure at stamp - offset, placed at stamp - (the offset at
  // insertion), moves the prediction by -u (offset - offset at insertion).
  const double c = std::cos(s.x[2]), sn = std::sin(s.x[2]);
  const Eigen::Vector3d v_marker(s.x[3] * c + s.x[4] * (-sn * o.x() - c * o.y()),
                                 s.x[3] * sn + s.x[4] * (c * o.x() - sn * o.y()), 0.0);
  const Eigen::Vector2d u = projection->J_point * v_marker;
  // u is only as good as (v, w): right after a start their variance is large, and an offset error
  // dt then moves the image by (u + du) dt. That second-order part goes into R (E[u u^T] =
  // u u^T + cov(u)); without it a first frame seen at v = 0 pinned the pose instead of the offset.
  const Eigen::Vector2d du_dv = projection->J_point * Eigen::Vector3d(c, sn, 0.0);
  const Eigen::Vector2d du_dw =
      projection->J_point * Eigen::Vector3d(-sn * o.x() - c * o.y(), c * o.x() - sn * o.y(), 0.0);
  const Eigen::Matrix2d cov_u = du_dv * du_dv.transpose() * s.P(3, 3) + du_dw * du_dw.transpose() * s.P(4, 4) +
                                (du_dv * du_dw.transpose() + du_dw * du_dv.transpose()) * s.P(3, 4);
  const long k = kFirstOffset + m.camera;
  H.setZero();
  H.leftCols<3>() = projection->J_pose;
  r = m.z.head<2>() - (projection->pixel - u * (s.x[k] - m.offset_at_insertion_s));
  const Eigen::Matrix2d R_pixel = camera.noise.scale() * m.R.topLeftCorner<2, 2>();
  R = R_pixel + camera.jitter.pixel_covariance(u) + s.P(k, k) * cov_u;
  H.col(k) = -u;
  innovation.r_px = r;
  innovation.S_state_px2 = H * s.P * H.transpose();
  innovation.R_detector_px2 = m.R.topLeftCorner<2, 2>();
  innovation.S_px2 = innovation.S_state_px2 + R_pixel;
  innovation.u_px_per_s = u;
  innovation.projected = true;
  return true;
}

FusionFilter::Snapshot FusionFilter::fresh_snapshot(double t) const {
  const long n = static_cast<long>(cameras_.size());
  Snapshot s;
  s.t = t;
  s.x = Eigen::VectorXd::Zero(kFirstOffset + n);
  s.P = Eigen::MatrixXd::Zero(kFirstOffset + n, kFirstOffset + n);
  // The wheel scales and the time offsets belong to the robot and the cameras, not to this start:
  // a re-initialization keeps them.
  const long kept = n + 2;
  if (initialized()) {
    const Snapshot& newest = history_.back().after;
    s.x.tail(kept) = newest.x.tail(kept);
    s.P.bottomRightCorner(kept, kept) = newest.P.bottomRightCorner(kept, kept);
  } else {
    const double scale_var = config_.estimate_wheel_scale ? std::pow(config_.robot.noise.scale_std, 2) : 0.0;
    s.P(kScaleLeft, kScaleLeft) = scale_var;
    s.P(kScaleRight, kScaleRight) = scale_var;
    for (long c = 0; c < n; ++c) {
      s.x[kFirstOffset + c] = cameras_[c].timing.initial_offset_s;
      s.P(kFirstOffset + c, kFirstOffset + c) = cameras_[c].timing.initial_std_s * cameras_[c].timing.initial_std_s;
    }
  }
  return s;
}

void FusionFilter::hold_offsets(Eigen::MatrixXd& K) const {
  // A Schmidt (consider) update of the offsets: they enter the prediction and its covariance but
  // the gain does not move them. The Joseph form keeps P right for this gain, so they keep their
  // prior uncertainty and the cross-covariances follow.
  const long n = K.rows() - kFirstOffset;
  if (n > 0) K.bottomRows(n).setZero();
}

void FusionFilter::diffuse_offsets(Snapshot& s, double dt) const {
  if (!(dt > 0.0)) return;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const double q = cameras_[c].timing.random_walk_s_per_sqrt_s;
    s.P(kFirstOffset + static_cast<long>(c), kFirstOffset + static_cast<long>(c)) += q * q * dt;
  }
}

}  // namespace mcl::motion
