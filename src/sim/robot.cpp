#include "multicam_localization/sim/robot.hpp"

#include "sim_random.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mcl::sim {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;

double wrap_angle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// p_world of `rel` applied after `base` (SE(2) composition).
Pose2D compose(const Pose2D& base, const Pose2D& rel) {
  const double c = std::cos(base.yaw_rad), s = std::sin(base.yaw_rad);
  return {base.x_m + c * rel.x_m - s * rel.y_m, base.y_m + s * rel.x_m + c * rel.y_m,
          wrap_angle(base.yaw_rad + rel.yaw_rad)};
}

Pose2D relative(const Pose2D& from, const Pose2D& to) {
  const double c = std::cos(from.yaw_rad), s = std::sin(from.yaw_rad);
  const double dx = to.x_m - from.x_m, dy = to.y_m - from.y_m;
  return {c * dx + s * dy, -s * dx + c * dy, wrap_angle(to.yaw_rad - from.yaw_rad)};
}

int32_t wrap_int32(int64_t v) { return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(v))); }

}  // namespace

PathSegment PathSegment::straight(double length_m, double speed_mps) {
  PathSegment s;
  s.kind = Kind::kStraight;
  s.length_m = length_m;
  s.speed_mps = speed_mps;
  return s;
}

PathSegment PathSegment::arc(double radius_m, double angle_rad, double speed_mps) {
  PathSegment s;
  s.kind = Kind::kArc;
  s.radius_m = radius_m;
  s.angle_rad = angle_rad;
  s.speed_mps = speed_mps;
  return s;
}

PathSegment PathSegment::turn(double angle_rad, double yaw_rate_radps) {
  PathSegment s;
  s.kind = Kind::kTurn;
  s.angle_rad = angle_rad;
  s.yaw_rate_radps = yaw_rate_radps;
  return s;
}

double PathSegment::duration_s() const {
  switch (kind) {
    case Kind::kStraight:
      return length_m / speed_mps;
    case Kind::kArc:
      return radius_m * std::abs(angle_rad) / speed_mps;
    case Kind::kTurn:
      return std::abs(angle_rad) / yaw_rate_radps;
  }
  return 0.0;
}

double PathSegment::v_mps() const { return kind == Kind::kTurn ? 0.0 : speed_mps; }

double PathSegment::w_radps() const {
  const double T = duration_s();
  return kind == Kind::kStraight || T <= 0.0 ? 0.0 : angle_rad / T;
}

Eigen::Vector2d wheel_travel_m(double v_mps, double w_radps, double dt_s, double axle_length_m) {
  return {(v_mps - w_radps * axle_length_m / 2.0) * dt_s, (v_mps + w_radps * axle_length_m / 2.0) * dt_s};
}

std::vector<PathSegment> rounded_square_path(double half_extent_m, double corner_radius_m, double straight_speed_mps,
                                             double arc_speed_mps) {
  if (!(corner_radius_m > 0.0) || !(half_extent_m > corner_radius_m)) {
    throw std::invalid_argument("rounded_square_path: need half_extent_m > corner_radius_m > 0");
  }
  const double side = 2.0 * (half_extent_m - corner_radius_m);
  std::vector<PathSegment> path;
  path.push_back(PathSegment::straight(side / 2.0, straight_speed_mps));
  for (int corner = 0; corner < 4; ++corner) {
    path.push_back(PathSegment::arc(corner_radius_m, M_PI / 2.0, arc_speed_mps));
    path.push_back(PathSegment::straight(corner == 3 ? side / 2.0 : side, straight_speed_mps));
  }
  return path;
}

RobotState DiffDriveRobot::advance(const Piece& piece, double dt, double half_axle, double wheel_radius) {
  RobotState s = piece.start;
  const double v = piece.v, w = piece.w;
  const double th0 = piece.start.pose.yaw_rad;
  if (std::abs(w) < 1e-12) {
    s.pose.x_m += v * dt * std::cos(th0);
    s.pose.y_m += v * dt * std::sin(th0);
  } else {
    // Exact arc of a constant twist.
    const double th1 = th0 + w * dt;
    s.pose.x_m += v / w * (std::sin(th1) - std::sin(th0));
    s.pose.y_m -= v / w * (std::cos(th1) - std::cos(th0));
  }
  s.pose.yaw_rad = wrap_angle(th0 + w * dt);
  s.v_mps = v;
  s.w_radps = w;
  s.left_wheel_rad += (v - w * half_axle) * dt / wheel_radius * piece.slip_left;
  s.right_wheel_rad += (v + w * half_axle) * dt / wheel_radius * piece.slip_right;
  return s;
}

DiffDriveRobot::DiffDriveRobot(LabRobot config, uint64_t seed) : config_(std::move(config)), seed_(seed) {
  const auto& c = config_;
  if (!(c.drive.wheel_radius_m > 0.0) || !(c.drive.axle_length_m > 0.0) || c.drive.ticks_per_rev <= 0) {
    throw std::invalid_argument("robot: wheel_radius_m, axle_length_m and ticks_per_rev must be positive");
  }
  if (c.drive.marker_offset_m.head<2>().norm() > 1e-9)
    throw std::invalid_argument(
        "robot: the simulated robot's mast stands on base_link's origin: marker_offset_x_m and marker_offset_y_m "
        "must be 0");
  if (!(c.marker_radius_m() > 0.0) || !(c.marker_height_m() > c.base_height_m)) {
    throw std::invalid_argument("robot: marker_radius_m must be positive and marker_height_m above base_height_m");
  }
  if (c.wheel_slip_sigma < 0.0 || c.tick_noise < 0)
    throw std::invalid_argument("robot: wheel_slip_sigma and tick_noise must be >= 0");
  if (c.path.empty()) throw std::invalid_argument("robot: the scripted path is empty; give at least one segment");
  const double half_axle = c.drive.axle_length_m / 2.0;
  RobotState state;
  state.pose = c.start;
  double t = 0.0;
  for (size_t i = 0; i < c.path.size(); ++i) {
    const auto& seg = c.path[i];
    const double T = seg.duration_s();
    if (!(T > 0.0) || !std::isfinite(T)) {
      throw std::invalid_argument("robot: path segment " + std::to_string(i) +
                                  " has no positive finite duration (check its length/radius/angle and speed)");
    }
    Piece p;
    p.t0 = t;
    p.duration = T;
    p.v = seg.v_mps();
    p.w = seg.w_radps();
    if (c.wheel_slip_sigma > 0.0) {
      p.slip_left = 1.0 + c.wheel_slip_sigma * detail::gaussian(seed_, 0x51u, i, 0);
      p.slip_right = 1.0 + c.wheel_slip_sigma * detail::gaussian(seed_, 0x51u, i, 1);
    }
    p.start = state;
    state = advance(p, T, half_axle, c.drive.wheel_radius_m);
    loop_.push_back(p);
    t += T;
  }
  loop_period_s_ = t;
  loop_delta_ = state;
  loop_delta_.pose = relative(c.start, state.pose);
}

DiffDriveRobot::DiffDriveRobot(const DiffDriveRobot& other)
    : config_(other.config_),
      seed_(other.seed_),
      loop_period_s_(other.loop_period_s_),
      loop_(other.loop_),
      loop_delta_(other.loop_delta_) {
  std::lock_guard<std::mutex> lock(other.mutex_);
  commanded_ = other.commanded_;
  pruned_ = other.pruned_;
}

DiffDriveRobot& DiffDriveRobot::operator=(const DiffDriveRobot& other) {
  if (this == &other) return *this;
  std::vector<Piece> commanded;
  {
    std::lock_guard<std::mutex> lock(other.mutex_);
    commanded = other.commanded_;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  config_ = other.config_;
  seed_ = other.seed_;
  loop_period_s_ = other.loop_period_s_;
  loop_ = other.loop_;
  loop_delta_ = other.loop_delta_;
  commanded_ = std::move(commanded);
  pruned_ = other.pruned_;
  return *this;
}

RobotState DiffDriveRobot::scripted_state(double t) const {
  const double half_axle = config_.drive.axle_length_m / 2.0;
  const double loops = std::floor(t / loop_period_s_);
  double local = t - loops * loop_period_s_;
  if (local < 0.0) local = 0.0;
  // Loop start state after `loops` whole loops: pose composed loop_delta^k (exact for closed loops,
  // where loop_delta is the identity), wheel angles accumulate linearly.
  RobotState start;
  start.pose = config_.start;
  const long k = static_cast<long>(loops);
  const bool closed = std::abs(loop_delta_.pose.x_m) < 1e-9 && std::abs(loop_delta_.pose.y_m) < 1e-9 &&
                      std::abs(loop_delta_.pose.yaw_rad) < 1e-9;
  if (!closed) {
    for (long i = 0; i < k; ++i) start.pose = compose(start.pose, loop_delta_.pose);
  }
  start.left_wheel_rad = loops * loop_delta_.left_wheel_rad;
  start.right_wheel_rad = loops * loop_delta_.right_wheel_rad;
  auto it = std::upper_bound(loop_.begin(), loop_.end(), local, [](double v, const Piece& p) { return v < p.t0; });
  const Piece& piece = *(it == loop_.begin() ? it : it - 1);
  // Re-base the piece on this loop's start.
  Piece p = piece;
  p.start.pose = compose(start.pose, relative(config_.start, piece.start.pose));
  p.start.left_wheel_rad += start.left_wheel_rad;
  p.start.right_wheel_rad += start.right_wheel_rad;
  return advance(p, std::min(local - piece.t0, piece.duration), half_axle, config_.drive.wheel_radius_m);
}

RobotState DiffDriveRobot::state(double t) const {
  if (!(t >= 0.0) || !std::isfinite(t)) throw std::invalid_argument("robot: time must be finite and >= 0");
  std::lock_guard<std::mutex> lock(mutex_);
  if (commanded_.empty() || t < commanded_.front().t0) {
    if (pruned_)
      throw std::invalid_argument("robot: t=" + std::to_string(t) +
                                  " s is older than the kept command history (600 s)");
    return scripted_state(t);
  }
  auto it =
      std::upper_bound(commanded_.begin(), commanded_.end(), t, [](double v, const Piece& p) { return v < p.t0; });
  const Piece& piece = *(it - 1);
  return advance(piece, t - piece.t0, config_.drive.axle_length_m / 2.0, config_.drive.wheel_radius_m);
}

void DiffDriveRobot::command_velocity(double t, double v_mps, double w_radps) {
  if (!(t >= 0.0) || !std::isfinite(t) || !std::isfinite(v_mps) || !std::isfinite(w_radps)) {
    throw std::invalid_argument("robot: velocity command needs finite time >= 0 and finite speeds");
  }
  const RobotState now = state(t);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!commanded_.empty() && t < commanded_.back().t0) {
    throw std::invalid_argument("robot: velocity command at t=" + std::to_string(t) +
                                " s is older than the previous one; commands must come in time order");
  }
  Piece p;
  p.t0 = t;
  p.duration = std::numeric_limits<double>::infinity();
  p.v = std::clamp(v_mps, -config_.max_speed_mps, config_.max_speed_mps);
  p.w = std::clamp(w_radps, -config_.max_yaw_rate_radps, config_.max_yaw_rate_radps);
  p.start = now;
  if (!commanded_.empty()) commanded_.back().duration = t - commanded_.back().t0;
  commanded_.push_back(p);
  // Bound the history; the script before the first command stays reachable only while it is kept.
  const double keep_after = t - 600.0;
  size_t drop = 0;
  while (drop + 1 < commanded_.size() && commanded_[drop + 1].t0 < keep_after) ++drop;
  if (drop > 0) pruned_ = true;
  if (drop > 0) commanded_.erase(commanded_.begin(), commanded_.begin() + static_cast<long>(drop));
}

bool DiffDriveRobot::commanded() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !commanded_.empty();
}

Eigen::Isometry3d DiffDriveRobot::T_map_base(double t) const {
  const Pose2D p = pose(t);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
  return T;
}

Eigen::Vector3d DiffDriveRobot::marker_in_map(double t) const {
  const Pose2D p = pose(t);
  return {p.x_m, p.y_m, config_.marker_height_m()};
}

WheelTicks DiffDriveRobot::ticks(double t) const {
  const RobotState s = state(t);
  const double per_rad = config_.drive.ticks_per_rev / kTwoPi;
  int64_t left = static_cast<int64_t>(std::floor(s.left_wheel_rad * per_rad));
  int64_t right = static_cast<int64_t>(std::floor(s.right_wheel_rad * per_rad));
  if (config_.tick_noise > 0) {
    const uint64_t t_us = static_cast<uint64_t>(std::llround(t * 1e6));
    left += detail::uniform_int(seed_, 0x71u, t_us, 0, config_.tick_noise);
    right += detail::uniform_int(seed_, 0x71u, t_us, 1, config_.tick_noise);
  }
  if (config_.drive.invert_left) left = -left;
  if (config_.drive.invert_right) right = -right;
  return {wrap_int32(left + config_.initial_left_ticks), wrap_int32(right + config_.initial_right_ticks)};
}

}  // namespace mcl::sim
