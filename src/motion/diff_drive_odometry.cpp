#include "multicam_localization/motion/diff_drive_odometry.hpp"

#include <cmath>
#include <stdexcept>

namespace mcl::motion {

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);  // [-pi, pi]
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

Pose2D compose(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap_angle(a.yaw + b.yaw)};
}

Pose2D relative(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  const double dx = b.x - a.x, dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.yaw - a.yaw)};
}

int64_t counter_delta(int32_t previous, int32_t now) {
  // Unsigned arithmetic is modulo 2^32; reinterpreting as int32 picks the shortest signed delta.
  const uint32_t diff = static_cast<uint32_t>(now) - static_cast<uint32_t>(previous);
  return static_cast<int64_t>(static_cast<int32_t>(diff));
}

Pose2D integrate_arc(const Pose2D& start, double ds, double dth) {
  Pose2D end;
  end.yaw = wrap_angle(start.yaw + dth);
  if (std::abs(dth) < kArcThresholdRad) {
    // Runge-Kutta 2: straight line at the mid heading.
    const double mid = start.yaw + 0.5 * dth;
    end.x = start.x + ds * std::cos(mid);
    end.y = start.y + ds * std::sin(mid);
  } else {
    // x += R (sin th1 - sin th0), y -= R (cos th1 - cos th0), with the differences written as
    // products (sin a - sin b = 2 cos((a+b)/2) sin((a-b)/2), ...) so they do not cancel for small dth.
    const double R = ds / dth;
    const double mid = start.yaw + 0.5 * dth, chord_over_r = 2.0 * std::sin(0.5 * dth);
    end.x = start.x + R * chord_over_r * std::cos(mid);
    end.y = start.y + R * chord_over_r * std::sin(mid);
  }
  return end;
}

namespace {
// sin(h)/h and its derivative, with series near 0.
void sinc_and_derivative(double h, double* s, double* ds_dh) {
  if (std::abs(h) < 1e-4) {
    *s = 1.0 - h * h / 6.0;
    *ds_dh = -h / 3.0;
  } else {
    *s = std::sin(h) / h;
    *ds_dh = (h * std::cos(h) - std::sin(h)) / (h * h);
  }
}
}  // namespace

void arc_jacobians(const Pose2D& start, double ds, double dth, Eigen::Matrix3d* F_start,
                   Eigen::Matrix<double, 3, 2>* F_step) {
  const double h = 0.5 * dth;
  double s, sp;
  sinc_and_derivative(h, &s, &sp);
  const double a = start.yaw + h;
  const double ca = std::cos(a), sa = std::sin(a);
  if (F_start) {
    *F_start = Eigen::Matrix3d::Identity();
    (*F_start)(0, 2) = -ds * s * sa;
    (*F_start)(1, 2) = ds * s * ca;
  }
  if (F_step) {
    *F_step << s * ca, 0.5 * ds * (sp * ca - s * sa), s * sa, 0.5 * ds * (sp * sa + s * ca), 0.0, 1.0;
  }
}

Eigen::Matrix3d step_covariance(const RobotParams& params, double dl_m, double dr_m) {
  const double step = params.metres_per_tick();
  const double quant = params.noise.include_quantization ? step * step / 12.0 : 0.0;
  const double k = params.noise.slip_variance_m2_per_m;
  const double var_l = k * std::abs(dl_m) + (dl_m != 0.0 ? quant : 0.0);
  const double var_r = k * std::abs(dr_m) + (dr_m != 0.0 ? quant : 0.0);
  const double L = params.axle_length_m;
  const double ds = 0.5 * (dl_m + dr_m), dth = (dr_m - dl_m) / L;
  Eigen::Matrix<double, 3, 2> F_step;
  arc_jacobians(Pose2D{}, ds, dth, nullptr, &F_step);
  Eigen::Matrix2d J;  // (ds, dth) from (dl, dr)
  J << 0.5, 0.5, -1.0 / L, 1.0 / L;
  const Eigen::Matrix<double, 3, 2> G = F_step * J;
  return G * Eigen::Vector2d(var_l, var_r).asDiagonal() * G.transpose();
}

DiffDriveOdometry::DiffDriveOdometry(const RobotParams& params, int velocity_window, double max_wheel_speed_mps)
    : params_(params), velocity_window_(velocity_window), max_wheel_speed_mps_(max_wheel_speed_mps) {
  if (const std::string problem = params_.validate(); !problem.empty()) throw std::invalid_argument(problem);
  if (velocity_window_ < 1) throw std::invalid_argument("velocity_window must be >= 1");
  if (!(max_wheel_speed_mps_ > 0.0)) throw std::invalid_argument("max_wheel_speed_mps must be positive");
}

void DiffDriveOdometry::reset(const Pose2D& pose) {
  pose_ = pose;
  pose_.yaw = wrap_angle(pose_.yaw);
  covariance_.setZero();
  last_stamp_.reset();
  window_.clear();
  v_ = w_ = v_var_ = w_var_ = 0.0;
  last_dl_ = last_dr_ = 0.0;
}

DiffDriveOdometry::Status DiffDriveOdometry::update(double stamp_s, int32_t left_raw, int32_t right_raw) {
  if (!last_stamp_) {
    last_stamp_ = stamp_s;
    last_left_ = left_raw;
    last_right_ = right_raw;
    return Status::kInitialized;
  }
  const double dt = stamp_s - *last_stamp_;
  const int64_t dl_ticks = counter_delta(last_left_, left_raw);
  const int64_t dr_ticks = counter_delta(last_right_, right_raw);
  last_stamp_ = stamp_s;
  last_left_ = left_raw;
  last_right_ = right_raw;
  if (dt < 0.0) {
    window_.clear();
    v_ = w_ = 0.0;
    return Status::kTimeWentBackwards;
  }
  const double m = params_.metres_per_tick();
  const double dl = (params_.invert_left ? -1.0 : 1.0) * m * static_cast<double>(dl_ticks);
  const double dr = (params_.invert_right ? -1.0 : 1.0) * m * static_cast<double>(dr_ticks);
  // dt == 0 with motion, or motion faster than any wheel can go: a glitch, not travel.
  const double max_travel = max_wheel_speed_mps_ * dt + m;
  if (std::abs(dl) > max_travel || std::abs(dr) > max_travel) return Status::kImplausibleJump;

  const double ds = 0.5 * (dl + dr);
  const double dth = (dr - dl) / params_.axle_length_m;
  integrate_step(dl, dr, ds, dth);
  update_velocities(dt, dl, dr, ds, dth);
  return Status::kUpdated;
}

void DiffDriveOdometry::integrate_step(double dl, double dr, double ds, double dth) {
  Eigen::Matrix3d F;
  arc_jacobians(pose_, ds, dth, &F, nullptr);
  // The step covariance is in the start frame; rotate it into odom.
  Eigen::Matrix3d Rot = Eigen::Matrix3d::Identity();
  const double c = std::cos(pose_.yaw), s = std::sin(pose_.yaw);
  Rot.topLeftCorner<2, 2>() << c, -s, s, c;
  const Eigen::Matrix3d Q = step_covariance(params_, dl, dr);
  covariance_ = F * covariance_ * F.transpose() + Rot * Q * Rot.transpose();
  pose_ = integrate_arc(pose_, ds, dth);
  last_dl_ = dl;
  last_dr_ = dr;
  distance_m_ += std::abs(ds);
}

void DiffDriveOdometry::update_velocities(double dt, double dl, double dr, double ds, double dth) {
  // Velocities: travel over the window divided by its duration.
  const double m = params_.metres_per_tick();
  const double L = params_.axle_length_m;
  const double k = params_.noise.slip_variance_m2_per_m;
  const double q = params_.noise.include_quantization ? m * m / 12.0 : 0.0;
  const double var_l = k * std::abs(dl) + q, var_r = k * std::abs(dr) + q;
  window_.push_back({dt, ds, dth, 0.25 * (var_l + var_r), (var_l + var_r) / (L * L)});
  while (static_cast<int>(window_.size()) > velocity_window_) window_.pop_front();
  double T = 0.0, S = 0.0, TH = 0.0, VS = 0.0, VTH = 0.0;
  for (const auto& st : window_) {
    T += st.dt;
    S += st.ds;
    TH += st.dth;
    VS += st.var_ds;
    VTH += st.var_dth;
  }
  if (T > 0.0) {
    v_ = S / T;
    w_ = TH / T;
    v_var_ = VS / (T * T);
    w_var_ = VTH / (T * T);
  }
}

}  // namespace mcl::motion
