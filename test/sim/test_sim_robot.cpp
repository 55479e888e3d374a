// The robot model's encoder ticks integrate back to its true path (closed forms per segment, and
// exact-arc dead reckoning at 50 Hz), with the right encoder inverted and int32 wrap.
#include "multicam_localization/motion/robot_params.hpp"
#include "multicam_localization/sim/command_watchdog.hpp"
#include "multicam_localization/sim/lab_params.hpp"
#include "multicam_localization/sim/robot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

using mcl::sim::DiffDriveRobot;
using mcl::sim::LabRobot;
using mcl::sim::PathSegment;
using mcl::sim::WheelTicks;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Wrap-safe difference of two raw int32 counters (modulo 2^32).
int64_t tick_delta(int32_t now, int32_t before) {
  return static_cast<int32_t>(static_cast<uint32_t>(now) - static_cast<uint32_t>(before));
}

LabRobot test_robot() {
  LabRobot cfg = mcl::sim::LabParams::default_lab().robot;
  // The closed forms are for ideal wheels (the default lab slips and jitters, as a real floor).
  cfg.wheel_slip_sigma = 0.0;
  cfg.tick_noise = 0;
  // Start the counters just below the int32 limits so a lap wraps both of them.
  cfg.initial_left_ticks = std::numeric_limits<int32_t>::max() - 50000;
  cfg.initial_right_ticks = std::numeric_limits<int32_t>::min() + 50000;
  return cfg;
}

// Wheel travel (m) between two tick readings, undoing the wiring (right inverted).
Eigen::Vector2d travel(const LabRobot& cfg, const WheelTicks& a, const WheelTicks& b) {
  const double m_per_tick = 2.0 * M_PI * cfg.drive.wheel_radius_m / cfg.drive.ticks_per_rev;
  const double l = (cfg.drive.invert_left ? -1.0 : 1.0) * tick_delta(b.left, a.left) * m_per_tick;
  const double r = (cfg.drive.invert_right ? -1.0 : 1.0) * tick_delta(b.right, a.right) * m_per_tick;
  return {l, r};
}

TEST(SimRobot, DefaultLoopIsAClosedSixtySecondPath) {
  const DiffDriveRobot robot(test_robot(), 1);
  EXPECT_NEAR(robot.loop_period_s(), 60.0, 5.0);
  const auto p0 = robot.pose(0.0), p1 = robot.pose(robot.loop_period_s());
  EXPECT_NEAR(p0.x_m, p1.x_m, 1e-9);
  EXPECT_NEAR(p0.y_m, p1.y_m, 1e-9);
  EXPECT_NEAR(wrap(p0.yaw_rad - p1.yaw_rad), 0.0, 1e-9);
  // Marker at 1.65 m on base_link.
  EXPECT_DOUBLE_EQ(robot.marker_in_map(3.0).z(), 1.65);
}

TEST(SimRobot, TicksPerSegmentMatchTheClosedForm) {
  const LabRobot cfg = test_robot();
  const DiffDriveRobot robot(cfg, 1);
  const double m_per_tick = 2.0 * M_PI * cfg.drive.wheel_radius_m / cfg.drive.ticks_per_rev;
  double t = 0.0;
  for (int lap = 0; lap < 2; ++lap) {
    for (const auto& seg : cfg.path) {
      const double T = seg.duration_s();
      const Eigen::Vector2d lr = travel(cfg, robot.ticks(t), robot.ticks(t + T));
      // Closed form: straight -> both wheels the length; arc of radius R, angle a -> (R -+ L/2) a.
      double expect_l, expect_r;
      if (seg.kind == PathSegment::Kind::kStraight) {
        expect_l = expect_r = seg.length_m;
      } else {
        expect_l = (seg.radius_m - cfg.drive.axle_length_m / 2) * seg.angle_rad;
        expect_r = (seg.radius_m + cfg.drive.axle_length_m / 2) * seg.angle_rad;
      }
      EXPECT_NEAR(lr.x(), expect_l, 2.0 * m_per_tick) << "lap " << lap;
      EXPECT_NEAR(lr.y(), expect_r, 2.0 * m_per_tick) << "lap " << lap;
      // And the truth pose moved accordingly.
      const auto a = robot.pose(t), b = robot.pose(t + T);
      const double ds = (lr.x() + lr.y()) / 2.0, dth = (lr.y() - lr.x()) / cfg.drive.axle_length_m;
      EXPECT_NEAR(wrap(b.yaw_rad - a.yaw_rad), wrap(dth), 1e-3);
      const double chord = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
      const double expect_chord = std::abs(dth) < 1e-9 ? ds : 2.0 * ds / dth * std::sin(dth / 2.0);
      EXPECT_NEAR(chord, expect_chord, 1e-3);
      t += T;
    }
  }
  // The counters really wrapped: left started 50000 below INT32_MAX and went forward ~2 laps.
  EXPECT_LT(robot.ticks(t).left, 0);
}

// Exact-arc dead reckoning from 50 Hz ticks reproduces the true pose over a full lap (tick
// quantization only), for the script and for velocity commands.
void expect_dead_reckoning_follows_truth(const DiffDriveRobot& robot, double t0, double t1, double tol_m) {
  const LabRobot& cfg = robot.config();
  auto est = robot.pose(t0);
  WheelTicks prev = robot.ticks(t0);
  double worst = 0.0;
  for (double t = t0 + 0.02; t <= t1 + 1e-9; t += 0.02) {
    const WheelTicks now = robot.ticks(t);
    const Eigen::Vector2d lr = travel(cfg, prev, now);
    prev = now;
    const double ds = (lr.x() + lr.y()) / 2.0, dth = (lr.y() - lr.x()) / cfg.drive.axle_length_m;
    const double chord = std::abs(dth) < 1e-12 ? ds : 2.0 * ds / dth * std::sin(dth / 2.0);
    est.x_m += chord * std::cos(est.yaw_rad + dth / 2.0);
    est.y_m += chord * std::sin(est.yaw_rad + dth / 2.0);
    est.yaw_rad = wrap(est.yaw_rad + dth);
    const auto truth = robot.pose(t);
    worst = std::max(worst, std::hypot(est.x_m - truth.x_m, est.y_m - truth.y_m));
    ASSERT_NEAR(wrap(est.yaw_rad - truth.yaw_rad), 0.0, 5e-3) << "t=" << t;
  }
  EXPECT_LT(worst, tol_m);
}

TEST(SimRobot, TicksIntegrateBackToTheTruePath) {
  const DiffDriveRobot robot(test_robot(), 1);
  expect_dead_reckoning_follows_truth(robot, 0.0, robot.loop_period_s(), 0.005);
}

TEST(SimRobot, VelocityCommandsSwitchFromTheScriptAndFollowExactArcs) {
  DiffDriveRobot robot(test_robot(), 1);
  const auto at5 = robot.pose(5.0);
  robot.command_velocity(5.0, 0.2, 0.5);
  EXPECT_TRUE(robot.commanded());
  const double dt = 2.0;
  const auto p = robot.pose(5.0 + dt);
  const double th1 = at5.yaw_rad + 0.5 * dt;
  EXPECT_NEAR(p.x_m, at5.x_m + 0.2 / 0.5 * (std::sin(th1) - std::sin(at5.yaw_rad)), 1e-12);
  EXPECT_NEAR(p.y_m, at5.y_m - 0.2 / 0.5 * (std::cos(th1) - std::cos(at5.yaw_rad)), 1e-12);
  // Before the command, the script still holds.
  const DiffDriveRobot scripted(test_robot(), 1);
  EXPECT_DOUBLE_EQ(robot.pose(4.0).x_m, scripted.pose(4.0).x_m);
  robot.command_velocity(8.0, 0.0, -1.0);  // turn on the spot
  robot.command_velocity(9.0, 5.0, 0.0);   // clamped to max_speed_mps
  EXPECT_DOUBLE_EQ(robot.state(9.5).v_mps, robot.config().max_speed_mps);
  expect_dead_reckoning_follows_truth(robot, 5.0, 12.0, 0.005);
  EXPECT_THROW(robot.command_velocity(7.0, 0.1, 0.0), std::invalid_argument);
  EXPECT_THROW(robot.command_velocity(10.0, std::nan(""), 0.0), std::invalid_argument);
}

TEST(SimRobot, SlipAndTickNoiseAreSeededAndBounded) {
  LabRobot cfg = test_robot();
  cfg.wheel_slip_sigma = 0.02;
  cfg.tick_noise = 3;
  const DiffDriveRobot a(cfg, 5), b(cfg, 5), c(cfg, 6);
  const DiffDriveRobot exact(test_robot(), 5);
  int differs = 0;
  for (double t = 0.0; t < 30.0; t += 0.37) {
    EXPECT_EQ(a.ticks(t).left, b.ticks(t).left);
    EXPECT_EQ(a.ticks(t).right, b.ticks(t).right);
    differs += (a.ticks(t).left != c.ticks(t).left) ? 1 : 0;
    // Slip changes the ticks but never the true pose.
    EXPECT_DOUBLE_EQ(a.pose(t).x_m, exact.pose(t).x_m);
  }
  EXPECT_GT(differs, 10);
  // Over the first straight the slip factor shows up in the counts (about 2 % of ~20000 ticks).
  const double T = cfg.path[0].duration_s();
  const double exact_ticks = std::abs(static_cast<double>(tick_delta(exact.ticks(T).left, exact.ticks(0.0).left)));
  const double slipped = std::abs(static_cast<double>(tick_delta(a.ticks(T).left, a.ticks(0.0).left)));
  EXPECT_GT(std::abs(slipped - exact_ticks), 6.0);
  EXPECT_LT(std::abs(slipped - exact_ticks), 0.1 * exact_ticks);
}

// The simulated robot and its estimators share one description: config/robot.yaml read by
// motion::read_robot_params_file is the default lab's drive, field by field.
TEST(SimRobot, TheLabRobotIsConfigRobotYaml) {
  using mcl::sim::LabParams;
  const mcl::motion::RobotParams file =
      mcl::motion::read_robot_params_file(std::string(MCL_SOURCE_DIR) + "/config/robot.yaml");
  const LabParams lab_params = LabParams::default_lab();
  const mcl::motion::RobotParams& lab = lab_params.robot.drive;
  EXPECT_EQ(lab.ticks_per_rev, file.ticks_per_rev);
  EXPECT_EQ(lab.wheel_radius_m, file.wheel_radius_m);
  EXPECT_EQ(lab.axle_length_m, file.axle_length_m);
  EXPECT_EQ(lab.invert_left, file.invert_left);
  EXPECT_EQ(lab.invert_right, file.invert_right);
  EXPECT_EQ(lab.marker_offset_m, file.marker_offset_m);
  EXPECT_EQ(lab.marker_radius_m, file.marker_radius_m);
  EXPECT_EQ(lab.marker_radius_m, 0.06);
  EXPECT_EQ(lab_params.robot.marker_height_m(), file.marker_offset_m.z());
  // A marker off base_link's origin is refused: the rendered mast stands there.
  LabRobot off = test_robot();
  off.drive.marker_offset_m.x() = 0.05;
  EXPECT_THROW(DiffDriveRobot(off, 1), std::invalid_argument);
}

TEST(SimRobot, BadConfigIsRejected) {
  LabRobot cfg = test_robot();
  cfg.drive.wheel_radius_m = 0.0;
  EXPECT_THROW(DiffDriveRobot(cfg, 1), std::invalid_argument);
  cfg = test_robot();
  cfg.path = {PathSegment::straight(1.0, 0.0)};
  EXPECT_THROW(DiffDriveRobot(cfg, 1), std::invalid_argument);
  const DiffDriveRobot ok(test_robot(), 1);
  EXPECT_THROW(ok.state(-1.0), std::invalid_argument);
}

}  // namespace

TEST(SimRobot, CommandWatchdogStopsOnceWhenCommandsGoQuiet) {
  mcl::sim::CommandWatchdog w(0.5);
  EXPECT_FALSE(w.should_stop(100.0));  // never commanded: the script drives
  w.commanded(1.0);
  EXPECT_FALSE(w.should_stop(1.4));
  EXPECT_FALSE(w.should_stop(1.5));  // not more than the timeout yet
  EXPECT_TRUE(w.should_stop(1.6));
  EXPECT_FALSE(w.should_stop(2.0));  // stopped already
  w.commanded(3.0);
  EXPECT_FALSE(w.should_stop(3.2));
  EXPECT_TRUE(w.should_stop(4.0));
}

// set_path_speed drives the same loop faster: same closed path, period scaled by 1 / factor, the
// fastest forward speed as asked; out-of-range speeds are refused with the range.
TEST(SimRobot, PathSpeedScalesTheDefaultLoop) {
  mcl::sim::LabParams lab = mcl::sim::LabParams::default_lab();
  const double v0 = lab.path_speed_mps();
  EXPECT_NEAR(v0, 0.16, 1e-12);
  lab.robot.wheel_slip_sigma = 0.0;
  const DiffDriveRobot slow(lab.robot, 1);
  lab.set_path_speed(1.0);
  EXPECT_NEAR(lab.path_speed_mps(), 1.0, 1e-12);
  const DiffDriveRobot fast(lab.robot, 1);
  const double k = 1.0 / v0;
  EXPECT_NEAR(fast.loop_period_s(), slow.loop_period_s() / k, 1e-9);
  for (double t : {0.0, 1.3, 4.7, 7.9}) {
    const auto a = slow.pose(t * k), b = fast.pose(t);
    EXPECT_NEAR(a.x_m, b.x_m, 1e-9);
    EXPECT_NEAR(a.y_m, b.y_m, 1e-9);
    EXPECT_NEAR(wrap(a.yaw_rad - b.yaw_rad), 0.0, 1e-9);
    EXPECT_LE(fast.state(t).v_mps, 1.0 + 1e-12);
  }
  for (double bad : {0.0, -0.2, 1.01, std::nan("")}) {
    try {
      lab.set_path_speed(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("(0, 1]"), std::string::npos) << e.what();
    }
  }
}
