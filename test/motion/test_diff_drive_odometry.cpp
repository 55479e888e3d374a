// Differential-drive odometry against closed forms: counter wrap, straight line, pure rotation,
// circular arcs (exact for any step size), covariance model against Monte Carlo.
#include "multicam_localization/motion/diff_drive_odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

using namespace mcl::motion;

namespace {

RobotParams lab_robot() {
  RobotParams p;  // the defaults are config/robot.yaml's values
  return p;
}

// Feeds the odometry raw counters for wheel travels given in ticks (forward positive), applying the
// lab robot's wiring (right encoder inverted) so the test drives the real sign convention.
struct Driver {
  DiffDriveOdometry odom;
  int32_t left_raw, right_raw;
  double t = 0.0;
  Driver(const RobotParams& p, int32_t l0 = 0, int32_t r0 = 0) : odom(p), left_raw(l0), right_raw(r0) {
    odom.update(t, left_raw, right_raw);
  }
  DiffDriveOdometry::Status step(int64_t dl_ticks, int64_t dr_ticks, double dt = 0.02) {
    const auto& p = odom.params();
    left_raw = static_cast<int32_t>(static_cast<uint32_t>(left_raw) +
                                    static_cast<uint32_t>((p.invert_left ? -1 : 1) * dl_ticks));
    right_raw = static_cast<int32_t>(static_cast<uint32_t>(right_raw) +
                                     static_cast<uint32_t>((p.invert_right ? -1 : 1) * dr_ticks));
    t += dt;
    return odom.update(t, left_raw, right_raw);
  }
};

}  // namespace

TEST(CounterDelta, WrapsAtBothEnds) {
  const int32_t max = std::numeric_limits<int32_t>::max();
  const int32_t min = std::numeric_limits<int32_t>::min();
  EXPECT_EQ(counter_delta(max, min), 1);
  EXPECT_EQ(counter_delta(min, max), -1);
  EXPECT_EQ(counter_delta(max - 9, min + 10), 20);
  EXPECT_EQ(counter_delta(min + 10, max - 9), -20);
  EXPECT_EQ(counter_delta(-5, 7), 12);
  EXPECT_EQ(counter_delta(7, -5), -12);
  EXPECT_EQ(counter_delta(0, 0), 0);
  EXPECT_EQ(counter_delta(0, max), max);
}

TEST(DiffDriveOdometry, StraightLineAcrossCounterOverflowAndUnderflow) {
  const RobotParams p = lab_robot();
  const int32_t max = std::numeric_limits<int32_t>::max();
  // Left counts up through +2^31, the inverted right counts down through -2^31.
  Driver d(p, max - 1000, std::numeric_limits<int32_t>::min() + 1000);
  for (int i = 0; i < 50; ++i) d.step(100, 100);
  const double expected = 5000 * p.metres_per_tick();
  EXPECT_NEAR(d.odom.pose().x, expected, 1e-12);
  EXPECT_NEAR(d.odom.pose().y, 0.0, 1e-12);
  EXPECT_NEAR(d.odom.pose().yaw, 0.0, 1e-12);
  EXPECT_LT(d.left_raw, 0);  // really wrapped
  EXPECT_GT(d.right_raw, 0);
  // And back again through the same boundaries.
  for (int i = 0; i < 50; ++i) d.step(-100, -100);
  EXPECT_NEAR(d.odom.pose().x, 0.0, 1e-12);
  EXPECT_GT(d.left_raw, 0);
}

TEST(DiffDriveOdometry, OneWheelRevolutionIsTheWheelCircumference) {
  const RobotParams p = lab_robot();
  Driver d(p);
  for (int i = 0; i < 22; ++i) d.step(1000, 1000);
  d.step(16, 16);  // 22016 ticks in total
  EXPECT_NEAR(d.odom.pose().x, 2.0 * M_PI * 0.035, 1e-12);
}

TEST(DiffDriveOdometry, RightEncoderInversionIsApplied) {
  RobotParams p = lab_robot();
  DiffDriveOdometry odom(p);
  odom.update(0.0, 0, 0);
  // As wired: driving forward, left counts up and right counts down.
  odom.update(0.1, 1000, -1000);
  EXPECT_GT(odom.pose().x, 0.0);
  EXPECT_NEAR(odom.pose().yaw, 0.0, 1e-15);
  p.invert_right = false;
  DiffDriveOdometry uninverted(p);
  uninverted.update(0.0, 0, 0);
  uninverted.update(0.1, 1000, -1000);
  EXPECT_NEAR(uninverted.pose().x, 0.0, 1e-15);  // read without inversion it is a spin on the spot
  EXPECT_LT(uninverted.pose().yaw, 0.0);
}

TEST(DiffDriveOdometry, PureRotationTurnsOnTheSpot) {
  const RobotParams p = lab_robot();
  Driver d(p);
  const int steps = 100, ticks = 200;
  for (int i = 0; i < steps; ++i) d.step(-ticks, ticks);  // counter-clockwise
  const double expected = wrap_angle(2.0 * steps * ticks * p.metres_per_tick() / p.axle_length_m);
  EXPECT_NEAR(d.odom.pose().yaw, expected, 1e-12);
  EXPECT_NEAR(d.odom.pose().x, 0.0, 1e-12);
  EXPECT_NEAR(d.odom.pose().y, 0.0, 1e-12);
  EXPECT_NEAR(d.odom.linear_velocity_mps(), 0.0, 1e-12);
  EXPECT_NEAR(d.odom.angular_velocity_radps(), 2.0 * ticks * p.metres_per_tick() / p.axle_length_m / 0.02, 1e-9);
}

// Constant wheel travels trace a circle of radius R = L/2 (dl + dr)/(dr - dl) about (0, R):
// x = R sin(th), y = R (1 - cos th). The exact arc update hits it for any step size.
TEST(DiffDriveOdometry, ArcsMatchTheClosedFormForAnyStepSize) {
  const RobotParams p = lab_robot();
  const double m = p.metres_per_tick(), L = p.axle_length_m;
  for (const auto& [dl, dr, steps] : {std::tuple<int, int, int>{300, 500, 200},
                                      {500, 300, 200},
                                      {4000, 9000, 7},
                                      {-300, -200, 300},
                                      {100, 101, 1000}}) {
    Driver d(p);
    for (int i = 0; i < steps; ++i) d.step(dl, dr);
    const double R = 0.5 * L * (dl + dr) / double(dr - dl);
    const double th = steps * (dr - dl) * m / L;
    EXPECT_NEAR(d.odom.pose().x, R * std::sin(th), 1e-9) << dl << " " << dr;
    EXPECT_NEAR(d.odom.pose().y, R * (1.0 - std::cos(th)), 1e-9) << dl << " " << dr;
    EXPECT_NEAR(d.odom.pose().yaw, wrap_angle(th), 1e-12);
    EXPECT_NEAR(d.odom.linear_velocity_mps(), 0.5 * (dl + dr) * m / 0.02, 1e-9);
  }
}

TEST(IntegrateArc, SmallTurnLimitIsContinuous) {
  const Pose2D start{1.0, 2.0, 0.7};
  // Just below the Runge-Kutta threshold the RK2 form equals the exact arc (sinc form, no
  // cancellation) to O(ds dth^2); just above it the R (sin th1 - sin th0) form does too.
  for (double dth : {0.99 * kArcThresholdRad, 1.01 * kArcThresholdRad, -0.99 * kArcThresholdRad}) {
    const double ds = 0.05, h = 0.5 * dth;
    const Pose2D a = integrate_arc(start, ds, dth);
    EXPECT_NEAR(a.x, start.x + ds * std::sin(h) / h * std::cos(start.yaw + h), 1e-12);
    EXPECT_NEAR(a.y, start.y + ds * std::sin(h) / h * std::sin(start.yaw + h), 1e-12);
  }
  // A single big step equals the closed form, where the seed's eq. 27c (x += R sin dth) would not.
  const double R = 0.8, dth = 1.2;
  const Pose2D c = integrate_arc(Pose2D{0, 0, 0.5}, R * dth, dth);
  EXPECT_NEAR(c.x, R * (std::sin(1.7) - std::sin(0.5)), 1e-12);
  EXPECT_NEAR(c.y, -R * (std::cos(1.7) - std::cos(0.5)), 1e-12);
}

TEST(IntegrateArc, JacobiansMatchFiniteDifferences) {
  for (double dth : {0.0, 1e-7, 0.3, -1.1}) {
    const Pose2D start{0.3, -0.2, 2.5};
    const double ds = 0.4;
    Eigen::Matrix3d F;
    Eigen::Matrix<double, 3, 2> G;
    arc_jacobians(start, ds, dth, &F, &G);
    const double h = 1e-6;
    auto vec = [](const Pose2D& p) { return Eigen::Vector3d(p.x, p.y, p.yaw); };
    const Eigen::Vector3d num_yaw = (vec(integrate_arc({start.x, start.y, start.yaw + h}, ds, dth)) -
                                     vec(integrate_arc({start.x, start.y, start.yaw - h}, ds, dth))) /
                                    (2 * h);
    const Eigen::Vector3d num_ds =
        (vec(integrate_arc(start, ds + h, dth)) - vec(integrate_arc(start, ds - h, dth))) / (2 * h);
    const double hd = 1e-4;  // larger step: R (sin th1 - sin th0) cancels near the threshold
    const Eigen::Vector3d num_dth =
        (vec(integrate_arc(start, ds, dth + hd)) - vec(integrate_arc(start, ds, dth - hd))) / (2 * hd);
    EXPECT_LT((F.col(2) - num_yaw).norm(), 1e-6) << dth;
    EXPECT_LT((G.col(0) - num_ds).norm(), 1e-6) << dth;
    EXPECT_LT((G.col(1) - num_dth).norm(), 1e-5) << dth;
  }
}

TEST(DiffDriveOdometry, StraightLineAlongTrackVarianceMatchesTheModel) {
  RobotParams p = lab_robot();
  p.noise.include_quantization = false;
  Driver d(p);
  const int steps = 100, ticks = 500;
  for (int i = 0; i < steps; ++i) d.step(ticks, ticks);
  const double D = steps * ticks * p.metres_per_tick();
  // var(ds) per step = (k|dl| + k|dr|)/4 = k ds / 2, summed along the line.
  EXPECT_NEAR(d.odom.covariance()(0, 0), 0.5 * p.noise.slip_variance_m2_per_m * D, 1e-12);
  // Heading: var(dth) = 2 k ds / L^2 per step, a random walk.
  EXPECT_NEAR(d.odom.covariance()(2, 2), 2.0 * p.noise.slip_variance_m2_per_m * D / (p.axle_length_m * p.axle_length_m),
              1e-12);
  EXPECT_GT(d.odom.covariance()(1, 1), 0.0);
}

// The propagated covariance is the covariance of the pose when the wheels slip as the model says.
TEST(DiffDriveOdometry, CovarianceMatchesMonteCarloOnAnArc) {
  RobotParams p = lab_robot();
  p.noise.slip_variance_m2_per_m = 1e-4;
  p.noise.include_quantization = false;
  const int steps = 60, runs = 3000;
  const double dl = 0.01, dr = 0.014;  // metres per step
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d predicted;
  Pose2D nominal;
  for (int r = 0; r < runs; ++r) {
    Pose2D pose;
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    for (int i = 0; i < steps; ++i) {
      const double l = dl + n01(rng) * std::sqrt(p.noise.slip_variance_m2_per_m * dl);
      const double rr = dr + n01(rng) * std::sqrt(p.noise.slip_variance_m2_per_m * dr);
      pose = integrate_arc(pose, 0.5 * (l + rr), (rr - l) / p.axle_length_m);
      if (r == 0) {
        Eigen::Matrix3d F;
        arc_jacobians(nominal, 0.5 * (dl + dr), (dr - dl) / p.axle_length_m, &F, nullptr);
        Eigen::Matrix3d Rot = Eigen::Matrix3d::Identity();
        Rot.topLeftCorner<2, 2>() << std::cos(nominal.yaw), -std::sin(nominal.yaw), std::sin(nominal.yaw),
            std::cos(nominal.yaw);
        P = F * P * F.transpose() + Rot * step_covariance(p, dl, dr) * Rot.transpose();
        nominal = integrate_arc(nominal, 0.5 * (dl + dr), (dr - dl) / p.axle_length_m);
      }
    }
    if (r == 0) predicted = P;
    const Eigen::Vector3d e(pose.x - nominal.x, pose.y - nominal.y, wrap_angle(pose.yaw - nominal.yaw));
    mean += e;
    second += e * e.transpose();
  }
  mean /= runs;
  const Eigen::Matrix3d sample = second / runs - mean * mean.transpose();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(sample(i, i) / predicted(i, i), 1.0, 0.12) << i;
  EXPECT_NEAR(sample(0, 1) / std::sqrt(sample(0, 0) * sample(1, 1)),
              predicted(0, 1) / std::sqrt(predicted(0, 0) * predicted(1, 1)), 0.08);
}

TEST(DiffDriveOdometry, BackwardsTimeAndGlitchesDoNotMoveThePose) {
  const RobotParams p = lab_robot();
  DiffDriveOdometry odom(p);
  EXPECT_EQ(odom.update(1.0, 0, 0), DiffDriveOdometry::Status::kInitialized);
  EXPECT_EQ(odom.update(1.1, 100, -100), DiffDriveOdometry::Status::kUpdated);
  const double x = odom.pose().x;
  EXPECT_EQ(odom.update(0.5, 5000, -5000), DiffDriveOdometry::Status::kTimeWentBackwards);
  EXPECT_EQ(odom.pose().x, x);
  EXPECT_EQ(odom.update(0.6, 5100, -5100), DiffDriveOdometry::Status::kUpdated);  // new baseline
  EXPECT_NEAR(odom.pose().x, x + 100 * p.metres_per_tick(), 1e-12);
  // An encoder reset (a jump of a million ticks in 20 ms = 10 m) is not travel.
  EXPECT_EQ(odom.update(0.62, 1005100, -1005100), DiffDriveOdometry::Status::kImplausibleJump);
  EXPECT_NEAR(odom.pose().x, x + 100 * p.metres_per_tick(), 1e-12);
}

TEST(RobotParams, ReadsTheRepositoryConfig) {
  const RobotParams p = read_robot_params_file(std::string(MCL_SOURCE_DIR) + "/config/robot.yaml");
  EXPECT_EQ(p.ticks_per_rev, 22016);
  EXPECT_TRUE(p.invert_right);
  EXPECT_FALSE(p.invert_left);
  EXPECT_GT(p.wheel_radius_m, 0.0);
  EXPECT_GT(p.marker_offset_m.z(), 0.0);
  EXPECT_THROW(read_robot_params_file("/nonexistent/robot.yaml"), std::runtime_error);
}
