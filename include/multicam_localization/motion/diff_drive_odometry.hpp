// Differential-drive wheel odometry from raw int32 encoder counters (REP-103: x forward, y left,
// yaw counter-clockwise positive, SI units).
//
// Seed 001 (section 5) gives theta += (l_left - l_right)/L, y += R (sin th1 - sin th0),
// x += R sin(th1 - th0). Those are not the exact arc update: with the centre of the axle moving on
// a circle of radius R = ds / dth (ds = (l_left + l_right)/2, dth = (l_right - l_left)/L for a
// counter-clockwise positive yaw), the exact displacement is
//   x1 = x0 + R (sin th1 - sin th0)        y1 = y0 - R (cos th1 - cos th0)
// which equals ds * sinc(dth/2) * (cos, sin)(th0 + dth/2). As diff_drive_controller does, a
// |dth| below a threshold uses the second-order Runge-Kutta (mid-heading straight-line) form
// ds * (cos, sin)(th0 + dth/2), the limit of the arc as dth -> 0, so R never divides by ~0.
#pragma once

#include "multicam_localization/motion/robot_params.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <deque>
#include <optional>

namespace mcl::motion {

struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
};

// Wraps an angle to (-pi, pi].
double wrap_angle(double a);
// SE(2): a (+) b (b expressed in a's frame), and the relative pose a^-1 (+) b.
Pose2D compose(const Pose2D& a, const Pose2D& b);
Pose2D relative(const Pose2D& a, const Pose2D& b);

// Difference now - previous of a counter that wraps at +-2^31 (both overflow and underflow): the
// shortest signed difference modulo 2^32, exact for |true difference| < 2^31.
int64_t counter_delta(int32_t previous, int32_t now);

// Below this |dth| (radians) the arc update uses the Runge-Kutta-2 form (diff_drive_controller's
// threshold).
constexpr double kArcThresholdRad = 1e-6;

// Exact arc integration of a step that travels ds along the path and turns by dth.
Pose2D integrate_arc(const Pose2D& start, double ds, double dth);

// Jacobians of integrate_arc: d(end)/d(start) (3x3) and d(end)/d(ds, dth) (3x2), continuous
// through dth = 0 (sinc form).
void arc_jacobians(const Pose2D& start, double ds, double dth, Eigen::Matrix3d* F_start,
                   Eigen::Matrix<double, 3, 2>* F_step);

// Covariance (3x3, of the end pose relative to the start frame) of one step with the wheel
// distances dl, dr under the RobotParams noise model (see WheelNoise).
Eigen::Matrix3d step_covariance(const RobotParams& params, double dl_m, double dr_m);

class DiffDriveOdometry {
 public:
  enum class Status {
    kInitialized,  // first sample: counters taken as the baseline, pose unchanged
    kUpdated,
    kTimeWentBackwards,  // stamp older than the previous one: baseline re-taken, pose kept
    kImplausibleJump,    // ticks imply a wheel faster than max_wheel_speed_mps: re-baselined, pose kept
  };

  // velocity_window: number of steps averaged for the velocity estimate (like diff_drive_controller's
  // velocity_rolling_window_size). max_wheel_speed_mps: steps above it are treated as an encoder
  // glitch or reset (not integrated).
  explicit DiffDriveOdometry(const RobotParams& params, int velocity_window = 5, double max_wheel_speed_mps = 5.0);

  /// Integrates the counters read at stamp_s (s); the Status says what became of the sample.
  Status update(double stamp_s, int32_t left_raw, int32_t right_raw);
  // Sets the pose (covariance zero) and forgets the counter baseline.
  void reset(const Pose2D& pose = Pose2D{});

  /// The integrated pose of base_link in odom.
  const Pose2D& pose() const { return pose_; }
  /// The pose's covariance (3x3, of x, y, yaw).
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  // Averaged over the velocity window (body frame: forward speed, yaw rate).
  double linear_velocity_mps() const { return v_; }
  double angular_velocity_radps() const { return w_; }
  // Variances of the velocity estimates from the same noise model.
  double linear_velocity_variance() const { return v_var_; }
  double angular_velocity_variance() const { return w_var_; }
  // Last step's wheel travel in metres (signs corrected: forward positive for both wheels).
  double last_left_m() const { return last_dl_; }
  double last_right_m() const { return last_dr_; }
  double total_distance_m() const { return distance_m_; }
  std::optional<double> last_stamp_s() const { return last_stamp_; }
  const RobotParams& params() const { return params_; }

 private:
  /// Moves the pose and its covariance along the arc (ds m, dth rad) of the wheel travels dl, dr (m).
  void integrate_step(double dl_m, double dr_m, double ds_m, double dth_rad);
  /// Adds the step (dt s) to the velocity window and re-estimates (v, w) and their variances over it.
  void update_velocities(double dt_s, double dl_m, double dr_m, double ds_m, double dth_rad);
  RobotParams params_;
  int velocity_window_;
  double max_wheel_speed_mps_;
  Pose2D pose_;
  Eigen::Matrix3d covariance_ = Eigen::Matrix3d::Zero();
  std::optional<double> last_stamp_;
  int32_t last_left_ = 0, last_right_ = 0;
  double v_ = 0.0, w_ = 0.0, v_var_ = 0.0, w_var_ = 0.0;
  double last_dl_ = 0.0, last_dr_ = 0.0, distance_m_ = 0.0;
  struct Step {
    double dt, ds, dth, var_ds, var_dth;
  };
  std::deque<Step> window_;
};

}  // namespace mcl::motion
