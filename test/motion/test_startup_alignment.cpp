// StartupAlignment: the fit of marker fixes to the odometry's marker track before the yaw is known.
#include "multicam_localization/motion/startup_alignment.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

using mcl::motion::StartupAlignment;

namespace {

Eigen::Matrix2d rotation(double yaw) { return Eigen::Rotation2Dd(yaw).toRotationMatrix(); }

// A fix's covariance elongated along a camera's ray (single view, shallow ray): sd_along x sd_across.
Eigen::Matrix2d ray_covariance(double ray_yaw, double sd_along, double sd_across) {
  const Eigen::Matrix2d R = rotation(ray_yaw);
  return R * Eigen::Vector2d(sd_along * sd_along, sd_across * sd_across).asDiagonal() * R.transpose();
}

}  // namespace

TEST(StartupAlignment, RecoversTheRotationAndTheNewestMarkerFromCrossingRays) {
  // Truth: map <- odom rotated by 0.7 rad and shifted; the marker drives 0.2 m along odom x. Four
  // cameras look along 0, 90, 180, 270 degrees: each fix is poor along its ray, good across it.
  const double yaw_true = 0.7;
  const Eigen::Vector2d shift(1.5, -0.4);
  std::mt19937 rng(3);
  std::normal_distribution<double> unit(0.0, 1.0);
  StartupAlignment alignment;
  Eigen::Vector2d newest_truth;
  for (int i = 0; i <= 40; ++i) {
    const Eigen::Vector2d odom(0.005 * i, 0.0002 * i * i * 0.05);
    const double ray = (i % 4) * M_PI / 2;
    const Eigen::Matrix2d C = ray_covariance(ray, 0.05, 0.002);
    const Eigen::Vector2d truth = shift + rotation(yaw_true) * odom;
    const Eigen::Vector2d noise = C.llt().matrixL() * Eigen::Vector2d(unit(rng), unit(rng));
    alignment.add(truth + noise, C, odom);
    newest_truth = truth;
  }
  // A guess 1 rad off with no confidence: the track decides.
  const auto fit = alignment.solve(yaw_true - 1.0, 3.14 * 3.14);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->fixes, 41);
  EXPECT_NEAR(fit->baseline_m, 0.2, 1e-3);
  const double sd_yaw = std::sqrt(fit->var_yaw);
  EXPECT_LT(std::abs(fit->yaw_map_odom - yaw_true), 4.0 * sd_yaw) << "sd " << sd_yaw;
  EXPECT_LT(sd_yaw, 0.05);
  const Eigen::Vector2d e = fit->marker_m - newest_truth;
  EXPECT_LT(e.dot(fit->marker_cov_m2.inverse() * e), 16.0) << e.transpose();
  // Crossing rays beat any single fix (5 cm along its ray).
  EXPECT_LT(std::sqrt(fit->marker_cov_m2.trace()), 0.01);
}

TEST(StartupAlignment, StandingStillGivesTheWeightedMeanAndKeepsTheGuess) {
  StartupAlignment alignment;
  const Eigen::Vector2d odom(0.3, 0.1);
  alignment.add(Eigen::Vector2d(1.0, 2.0), ray_covariance(0.0, 0.05, 0.002), odom);
  alignment.add(Eigen::Vector2d(1.02, 2.03), ray_covariance(M_PI / 2, 0.05, 0.002), odom);
  const auto fit = alignment.solve(0.4, 0.01);
  ASSERT_TRUE(fit);
  // Each fix is sure across its ray: x from the second (across = x), y from the first.
  EXPECT_NEAR(fit->marker_m.x(), 1.02, 1e-3);
  EXPECT_NEAR(fit->marker_m.y(), 2.0, 1e-3);
  EXPECT_NEAR(fit->yaw_map_odom, 0.4, 1e-9);  // no motion: only the prior speaks
  EXPECT_NEAR(fit->var_yaw, 0.01, 1e-9);
  EXPECT_DOUBLE_EQ(fit->baseline_m, 0.0);
}

TEST(StartupAlignment, LeavesAnOutlierOutAndRefusesBadConfig) {
  StartupAlignment alignment(300, 4.0);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector2d odom(0.01 * i, 0.0);
    const Eigen::Vector2d fix = odom + (i == 4 ? Eigen::Vector2d(0.0, 0.3) : Eigen::Vector2d::Zero());
    alignment.add(fix, 1e-6 * Eigen::Matrix2d::Identity(), odom);
  }
  const auto fit = alignment.solve(0.0, 1.0);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->fixes, 9);
  EXPECT_NEAR(fit->marker_m.x(), 0.09, 1e-6);
  EXPECT_NEAR(fit->marker_m.y(), 0.0, 1e-6);
  EXPECT_NEAR(fit->yaw_map_odom, 0.0, 1e-6);
  // A fix with a covariance that is not positive definite is not taken.
  alignment.add(Eigen::Vector2d(5, 5), Eigen::Matrix2d::Zero(), Eigen::Vector2d(0.1, 0.0));
  EXPECT_EQ(alignment.size(), 9);
  EXPECT_FALSE(StartupAlignment().solve(0.0, 1.0));
  EXPECT_THROW(StartupAlignment(1, 4.0), std::invalid_argument);
  EXPECT_THROW(StartupAlignment(10, 0.0), std::invalid_argument);
}
