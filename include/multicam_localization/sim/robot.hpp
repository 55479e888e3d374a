// Differential-drive robot model of the simulated lab: a scripted path (a loop of straight lines,
// arcs and turns on the spot) or velocity commands, with exact closed-form pose and wheel-encoder
// counters at any time. Every piece of motion is a constant twist (v, w), so pose and wheel angles
// are exact (no numerical integration), and the same seed always gives the same ticks.
#pragma once

#include "multicam_localization/motion/robot_params.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace mcl::sim {

// Planar pose of base_link in map: position (m) and heading (rad, counter-clockwise from +x).
struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// One piece of the scripted path. Positive angles turn left (counter-clockwise seen from above).
struct PathSegment {
  enum class Kind { kStraight, kArc, kTurn };
  Kind kind = Kind::kStraight;
  double length_m = 0.0;        // Straight: distance driven (> 0)
  double radius_m = 0.0;        // Arc: radius of base_link's path (> 0)
  double angle_rad = 0.0;       // Arc, Turn: signed heading change
  double speed_mps = 0.0;       // Straight, Arc: forward speed (> 0)
  double yaw_rate_radps = 0.0;  // Turn: |yaw rate| (> 0)

  /// A straight line, an arc or a turn on the spot, with the fields above.
  static PathSegment straight(double length_m, double speed_mps);
  static PathSegment arc(double radius_m, double angle_rad, double speed_mps);
  static PathSegment turn(double angle_rad, double yaw_rate_radps);
  /// Time to drive the segment (s).
  double duration_s() const;
  // Forward speed and yaw rate during the segment.
  double v_mps() const;
  double w_radps() const;
};

struct LabRobot {
  // The drive (wheel radius, axle, ticks per revolution, encoder signs) and base_link -> marker: the
  // numbers of config/robot.yaml, in the type the nodes read it into (motion::read_robot_params_file).
  // The sim drives its wheels with them and renders the marker there; the filter's noise model in it
  // is not used here (the sim's own slip and tick noise are below).
  motion::RobotParams drive;
  // Counter values at t = 0 (raw, as the hardware reports them); set near INT32_MAX to exercise wrap.
  int32_t initial_left_ticks = 0;
  int32_t initial_right_ticks = 0;
  // Wheel slip: each scripted segment gets a fixed per-wheel factor (1 + N(0, sigma)) by which the
  // wheel turns more (or less) than the ground motion needs, drawn from the seed. 0 = no slip.
  double wheel_slip_sigma = 0.0;
  // Tick noise: a uniform integer in [-tick_noise, tick_noise] added to each reported counter
  // (quantization jitter; it does not accumulate). 0 = exact counters.
  int tick_noise = 0;
  // Velocity commands are clamped to these.
  double max_speed_mps = 1.0;
  double max_yaw_rate_radps = 2.0;

  // The marker: a coloured sphere on a mast, centre at drive.marker_offset_m in base_link.
  double marker_height_m() const { return drive.marker_offset_m.z(); }
  double marker_radius_m() const { return drive.marker_radius_m; }  // robot.yaml's marker_radius_m
  Eigen::Vector3d marker_bgr{40.0, 200.0, 40.0};                    // bright green (orange is the reference points')
  // Body for rendering and occlusion (base_link at the floor under the axle centre).
  double base_length_m = 0.30;
  double base_width_m = 0.28;
  double base_height_m = 0.16;
  double mast_radius_m = 0.015;
  Eigen::Vector3d base_bgr{70.0, 60.0, 55.0};
  Eigen::Vector3d mast_bgr{150.0, 150.0, 150.0};

  // Scripted path, looped forever from `start`.
  Pose2D start;
  std::vector<PathSegment> path;
};

// Raw encoder counters as the WheelTicks message carries them (signs as wired, int32 wrap).
struct WheelTicks {
  int32_t left = 0;
  int32_t right = 0;
};

struct RobotState {
  Pose2D pose;
  double v_mps = 0.0;           // forward speed of base_link
  double w_radps = 0.0;         // yaw rate
  double left_wheel_rad = 0.0;  // accumulated wheel rotation since t = 0 (forward positive, with slip)
  double right_wheel_rad = 0.0;
};

class DiffDriveRobot {
 public:
  // Throws std::invalid_argument when the config is unusable (non-positive sizes, empty path...).
  DiffDriveRobot(LabRobot config, uint64_t seed);
  DiffDriveRobot(const DiffDriveRobot& other);
  DiffDriveRobot& operator=(const DiffDriveRobot& other);

  /// The robot's configuration as given.
  const LabRobot& config() const { return config_; }
  // Duration of one loop of the scripted path.
  double loop_period_s() const { return loop_period_s_; }

  // Exact state at time t >= 0 (s since the start of the simulation). Thread-safe.
  RobotState state(double t) const;
  Pose2D pose(double t) const { return state(t).pose; }
  // base_link in map (z = 0 on the floor).
  Eigen::Isometry3d T_map_base(double t) const;
  // Centre of the marker sphere in map.
  Eigen::Vector3d marker_in_map(double t) const;
  // Raw counters at time t: floor(rotation / 2 pi * ticks_per_rev) + initial, inverted per the
  // flags, wrapped to int32, plus tick noise (a deterministic function of seed and t).
  WheelTicks ticks(double t) const;

  // From time t on, drive with constant (v, w) (clamped to the limits) instead of the script, until
  // the next command. Commands must come in non-decreasing time; an older one throws
  // std::invalid_argument. History older than 600 s before the newest command is dropped.
  void command_velocity(double t, double v_mps, double w_radps);
  // True once a velocity command has been given (at any time).
  bool commanded() const;

 private:
  struct Piece {
    double t0 = 0.0;
    double duration = 0.0;  // infinite for the last commanded piece
    double v = 0.0, w = 0.0;
    double slip_left = 1.0, slip_right = 1.0;
    RobotState start;
  };
  /// The state dt (s) into `piece`: its start moved along the exact arc of its (v, w), wheels with its slip.
  static RobotState advance(const Piece& piece, double dt, double half_axle, double wheel_radius);
  /// The state of the looped script at t (s), ignoring velocity commands.
  RobotState scripted_state(double t) const;

  LabRobot config_;
  uint64_t seed_ = 0;
  double loop_period_s_ = 0.0;
  std::vector<Piece> loop_;  // one loop of the script, t0 relative to the loop start
  RobotState loop_delta_;    // state change over one loop (pose as a relative SE(2) motion)
  mutable std::mutex mutex_;
  std::vector<Piece> commanded_;  // velocity-command pieces in time order
  bool pruned_ = false;           // commanded_ lost its oldest pieces: earlier times are gone
};

// The default scripted path: a rounded square loop (straights and quarter arcs) of about 60 s around
// `centre`, half-width `half_extent_m`, corner radius `corner_radius_m`.
std::vector<PathSegment> rounded_square_path(double half_extent_m, double corner_radius_m, double straight_speed_mps,
                                             double arc_speed_mps);

// Closed-form wheel travel of a constant-twist motion (for tests and odometry checks):
// left = (v - w * axle / 2) * dt, right = (v + w * axle / 2) * dt, in metres.
Eigen::Vector2d wheel_travel_m(double v_mps, double w_radps, double dt_s, double axle_length_m);

}  // namespace mcl::sim
