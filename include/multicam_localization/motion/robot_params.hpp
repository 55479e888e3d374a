// Parameters of the differential-drive robot (config/robot.yaml is the single source: the wheel
// odometry node, the localizer, mcloc and the simulator all read it through read_robot_params_file).
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>

namespace mcl::motion {

// Encoder noise / wheel slip model used for the odometry covariance (and by the fusion filter's
// prediction). Per wheel and per step, the variance of the travelled distance d (metres) is
//   var(d) = slip_variance_m2_per_m * |d| + quantization variance (one tick, uniform: step^2 / 12)
// i.e. slip is a random walk in distance (it grows with the path, not with time), the classic
// model of Chong & Kleeman / Siegwart ("k |d|").
//
// The fusion filter splits that error in two: a systematic part, each wheel's scale error (a wheel
// a little larger than wheel_radius_m, a tyre under load; constant over metres, the error UMBmark
// calibrates away), which it estimates as two states, and the random rest. The wheel odometry alone
// cannot tell them apart and keeps the total, slip_variance_m2_per_m.
struct WheelNoise {
  double slip_variance_m2_per_m = 1e-5;  // (3.2 mm)^2 per metre travelled per wheel: all of the error
  bool include_quantization = true;
  // Prior standard deviation of each wheel's scale error (travelled / measured - 1).
  double scale_std = 0.005;
  // How fast the scale error changes with the path (floor, load, turns): its sd grows by this per
  // sqrt(m). 0.002: a scale that steps by ~0.3 % between stretches of ~1 m of different driving
  // (docs/motion.md#wheel-scale); 0.001 was too stiff to follow such steps where one camera alone
  // cannot see the error along its ray.
  double scale_random_walk_per_sqrt_m = 0.002;
  // What slip is left once the scales are estimated, m^2 per metre per wheel; unset: all of
  // slip_variance_m2_per_m (a robot whose error is only random slip).
  std::optional<double> random_slip_variance_m2_per_m;
  /// The random part of the slip (m^2 per metre per wheel): random_slip_variance_m2_per_m, or all of
  /// slip_variance_m2_per_m when unset.
  double random_slip_variance() const { return random_slip_variance_m2_per_m.value_or(slip_variance_m2_per_m); }
};

struct RobotParams {
  int ticks_per_rev = 22016;  // 512-pulse encoder x 43:1 gear (seed 001, section 5)
  double wheel_radius_m = 0.035;
  double axle_length_m = 0.235;  // distance between the two wheel contact points
  bool invert_left = false;
  bool invert_right = true;  // the lab robot's right encoder counts backwards going forward
  // base_link -> marker (the coloured head the cameras see), in base_link.
  Eigen::Vector3d marker_offset_m{0.0, 0.0, 1.65};
  // The marker is a sphere of this radius (its image centroid lies off the projected centre, which
  // the triangulator and the localizer correct); 0: a flat marker.
  double marker_radius_m = 0.0;
  WheelNoise noise;

  /// Wheel travel per encoder tick (m): 2 pi wheel_radius_m / ticks_per_rev.
  double metres_per_tick() const;
  std::string validate() const;  // "" when valid; else every problem, "; "-separated, naming the value
};

// Reads robot.yaml: ticks_per_rev, wheel_radius_m, axle_length_m, invert_left, invert_right,
// marker_height_m, optional marker_offset_x_m / marker_offset_y_m / marker_radius_m, optional
// slip_variance_m2_per_m, wheel_scale_std, wheel_scale_random_walk_per_sqrt_m,
// random_slip_variance_m2_per_m. Missing optional keys keep the defaults above; a missing required key or
// an invalid value throws std::runtime_error naming the file and the key.
RobotParams read_robot_params_file(const std::string& path);

}  // namespace mcl::motion
