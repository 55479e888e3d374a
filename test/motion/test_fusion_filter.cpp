// The fusion EKF against the synthetic run's ground truth: consistency (NEES in the 95 % band),
// late fixes give the same estimate as fixes delivered on time, outliers are gated, time jumps
// backwards reset the filter.
#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/motion/fusion_filter.hpp"
#include "synthetic_run.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>

using namespace mcl::motion;
namespace syn = mcl::motion::synthetic;

namespace {

Eigen::Vector3d error(const Pose2D& truth, const Pose2D& est) {
  return {truth.x - est.x, truth.y - est.y, wrap_angle(truth.yaw - est.yaw)};
}

FusionEvaluation play(const RobotParams& robot, const syn::Run& run, FusionParams cfg) {
  cfg.robot = robot;
  const auto rec = syn::to_records(run);
  return evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth);
}

}  // namespace

// Monte Carlo: the average NEES over runs and time must sit in the 95 % chi-square band. Samples
// within a run are correlated, so the band counts one independent sample per run and second
// (conservative: wider than for the 50 samples per second evaluated).
TEST(FusionFilter, NeesIsInsideThe95PercentBand) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-5;  // a slippery floor, so the fixes matter
  FusionParams cfg;
  double sum = 0.0;
  int runs = 12;
  double seconds = 0.0;
  for (int r = 0; r < runs; ++r) {
    syn::RunParams rc;
    rc.duration_s = 30.0;
    rc.seed = 100 + r;
    const auto run = syn::simulate(robot, rc);
    const FusionEvaluation res = play(robot, run, cfg);
    sum += res.nees_mean;
    seconds += rc.duration_s - 1.0;
    EXPECT_LT(res.fused_rms_m, res.vision_rms_m) << "run " << r;
    EXPECT_LT(res.fused_rms_m, res.odometry_rms_m) << "run " << r;
  }
  const double mean = sum / runs;
  std::cout << "NEES mean over " << runs << " runs: " << mean << std::endl;
  const double n = 3.0;      // (x, y, yaw)
  const double N = seconds;  // independent samples
  const double half_band = 1.96 * std::sqrt(2.0 * n / N);
  EXPECT_GT(mean, n - half_band) << "NEES mean " << mean;
  EXPECT_LT(mean, n + half_band) << "NEES mean " << mean;
}

TEST(FusionFilter, HorizontalMarkerOffsetIsHandled) {
  RobotParams robot;
  robot.marker_offset_m = Eigen::Vector3d(0.12, -0.05, 1.65);
  syn::RunParams rc;
  rc.duration_s = 40.0;
  const auto run = syn::simulate(robot, rc);
  const FusionEvaluation res = play(robot, run, FusionParams{});
  std::cout << "offset run: fused " << res.fused_rms_m << " m, vision " << res.vision_rms_m << " m, odometry "
            << res.odometry_rms_m << " m, NEES " << res.nees_mean << std::endl;
  EXPECT_LT(res.fused_rms_m, 0.7 * res.vision_rms_m);
  EXPECT_GT(res.nees_mean, 1.5);
  EXPECT_LT(res.nees_mean, 4.5);
  // Ignoring the offset in the filter (marker assumed above base_link) is measurably worse.
  RobotParams wrong = robot;
  wrong.marker_offset_m = Eigen::Vector3d(0.0, 0.0, 1.65);
  FusionParams cfg;
  cfg.robot = wrong;
  const auto rec = syn::to_records(run);
  const FusionEvaluation ignoring = evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth);
  EXPECT_GT(ignoring.fused_rms_m, 1.5 * res.fused_rms_m);
}

// A fix delivered late (after newer odometry) must give the same estimate as the same fix
// delivered on time, and must improve a drifted estimate.
TEST(FusionFilter, LateFixEqualsOnTimeFixAndImprovesTheEstimate) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-4;  // strong drift
  syn::RunParams rc;
  rc.duration_s = 8.0;
  rc.seed = 3;
  const auto run = syn::simulate(robot, rc);
  auto make = [&]() {
    FusionParams cfg;
    cfg.robot = robot;
    FusionFilter f(cfg);
    f.set_pose(0.0, run.truth[0], Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal());
    return f;
  };
  FusionFilter on_time = make(), late = make(), without = make();
  DiffDriveOdometry odom(robot);
  // Only one fix, at t = 6.0 (tick 300), delivered at once to one filter and 0.4 s late to the other.
  const auto& fix = run.fixes[60];
  ASSERT_NEAR(fix.t, 6.0, 1e-12);
  for (size_t i = 0; i < run.ticks.size(); ++i) {
    const double t = run.ticks[i].t;
    odom.update(t, run.ticks[i].left, run.ticks[i].right);
    on_time.add_odometry(t, odom.pose());
    late.add_odometry(t, odom.pose());
    without.add_odometry(t, odom.pose());
    if (i == 300) {
      EXPECT_EQ(on_time.add_position_fix(fix.t, fix.p, fix.cov), FusionFilter::FixResult::kAccepted);
    }
    if (i == 320) {
      EXPECT_EQ(late.add_position_fix(fix.t, fix.p, fix.cov), FusionFilter::FixResult::kAccepted);
    }
  }
  EXPECT_EQ(late.stats().late_measurements, 1u);
  EXPECT_LT((late.state() - on_time.state()).norm(), 1e-9);
  EXPECT_LT((late.covariance() - on_time.covariance()).norm(), 1e-12);
  const Pose2D truth = run.truth.back();
  const double err_late = error(truth, late.map_base()).head<2>().norm();
  const double err_without = error(truth, without.map_base()).head<2>().norm();
  EXPECT_LT(err_late, err_without);
  // Applying the same fix naively at arrival time (as if captured then) is worse: the robot moved.
  FusionFilter naive = make();
  DiffDriveOdometry odom2(robot);
  for (size_t i = 0; i < run.ticks.size(); ++i) {
    odom2.update(run.ticks[i].t, run.ticks[i].left, run.ticks[i].right);
    naive.add_odometry(run.ticks[i].t, odom2.pose());
    if (i == 320) naive.add_position_fix(run.ticks[i].t, fix.p, fix.cov);
  }
  EXPECT_LT(err_late, error(truth, naive.map_base()).head<2>().norm());
}

TEST(FusionFilter, OutlierFixesAreRejected) {
  RobotParams robot;
  syn::RunParams rc;
  rc.duration_s = 40.0;
  rc.outlier_fraction = 0.1;
  rc.seed = 11;
  const auto run = syn::simulate(robot, rc);
  const size_t outliers =
      std::count_if(run.fixes.begin(), run.fixes.end(), [](const syn::Fix& f) { return f.outlier; });
  ASSERT_GT(outliers, 20u);
  const FusionEvaluation res = play(robot, run, FusionParams{});
  // Every outlier (1-3 m off, sigma 3 cm) is gated; at threshold 4 almost no good fix is.
  EXPECT_GE(res.stats.fixes_rejected_outlier, outliers);
  EXPECT_LE(res.stats.fixes_rejected_outlier, outliers + 3);
  EXPECT_LT(res.fused_rms_m, 0.015);  // the fixes alone: sigma 3 cm per axis (vision RMS includes the outliers)

  // A single wrong fix leaves the state as it would be without it: b got the same odometry, no fix.
  FusionParams cfg;
  cfg.robot = robot;
  FusionFilter a(cfg), b(cfg);
  for (auto* f : {&a, &b}) {
    f->set_pose(0.0, Pose2D{1, 1, 0}, Eigen::Vector3d(1e-3, 1e-3, 1e-3).asDiagonal());
    f->add_odometry(0.0, Pose2D{});
    f->add_odometry(0.1, Pose2D{0.02, 0, 0});
  }
  EXPECT_EQ(a.add_position_fix(0.1, Eigen::Vector3d(3.0, 1.0, 1.65), Eigen::Matrix3d::Identity() * 1e-3),
            FusionFilter::FixResult::kRejectedOutlier);
  EXPECT_GT(a.stats().last_mahalanobis, 4.0);
  EXPECT_NEAR(a.map_base().x, 1.02, 1e-9);
  EXPECT_EQ(a.stats().fixes_rejected_outlier, 1u);
  EXPECT_DOUBLE_EQ(a.time(), b.time());
  EXPECT_LT((a.state() - b.state()).cwiseAbs().maxCoeff(), 1e-12)
      << a.state().transpose() << " vs " << b.state().transpose();
  EXPECT_LT((a.covariance() - b.covariance()).cwiseAbs().maxCoeff(), 1e-15) << a.covariance() << "\nvs\n"
                                                                            << b.covariance();
  // Malformed covariances are refused, not fused.
  EXPECT_EQ(a.add_position_fix(0.1, Eigen::Vector3d(1.02, 1.0, 1.65), -Eigen::Matrix3d::Identity()),
            FusionFilter::FixResult::kRejectedInvalid);
  EXPECT_EQ(a.add_position_fix(0.1, Eigen::Vector3d(NAN, 1.0, 1.65), Eigen::Matrix3d::Identity()),
            FusionFilter::FixResult::kRejectedInvalid);
  // A fixed-height fix (zero z variance, z off the marker height) is fused in 2D, not refused.
  Eigen::Matrix3d fixed = Eigen::Matrix3d::Zero();
  fixed(0, 0) = fixed(1, 1) = 1e-3;
  EXPECT_EQ(a.add_position_fix(0.1, Eigen::Vector3d(1.02, 1.0, 1.0), fixed), FusionFilter::FixResult::kAccepted);
}

TEST(FusionFilter, BackwardsTimeJumpResets) {
  FusionFilter f{FusionParams{}};
  f.add_odometry(10.0, Pose2D{});
  EXPECT_EQ(f.add_position_fix(10.0, Eigen::Vector3d(1, 2, 1.65), Eigen::Matrix3d::Identity() * 1e-3),
            FusionFilter::FixResult::kInitialized);
  f.add_odometry(10.1, Pose2D{0.03, 0, 0});
  ASSERT_TRUE(f.initialized());
  EXPECT_NEAR(f.map_base().x, 1.03, 1e-6);
  // A rosbag loops: odometry time goes back 10 s.
  EXPECT_FALSE(f.add_odometry(0.1, Pose2D{}));
  EXPECT_FALSE(f.initialized());
  EXPECT_EQ(f.stats().resets, 1u);
  EXPECT_NE(f.stats().last_warning.find("back"), std::string::npos);
  EXPECT_EQ(f.add_position_fix(0.2, Eigen::Vector3d(4, 5, 1.65), Eigen::Matrix3d::Identity() * 1e-3),
            FusionFilter::FixResult::kInitialized);
  EXPECT_NEAR(f.map_base().y, 5.0, 1e-9);
  // The node's clock check does the same.
  EXPECT_FALSE(f.check_clock(5.0));
  EXPECT_TRUE(f.check_clock(1.0));
  EXPECT_FALSE(f.initialized());
  EXPECT_EQ(f.stats().resets, 2u);
  // Initialized by a fix before any odometry: the first odometry sample is the reference, not a jump.
  EXPECT_EQ(f.add_position_fix(1.0, Eigen::Vector3d(4, 5, 1.65), Eigen::Matrix3d::Identity() * 1e-3),
            FusionFilter::FixResult::kInitialized);
  f.add_odometry(1.05, Pose2D{3.0, 1.0, 0.5});
  EXPECT_NEAR(f.map_base().x, 4.0, 1e-9);
  f.add_odometry(1.10, Pose2D{3.0 + 0.02 * std::cos(0.5), 1.0 + 0.02 * std::sin(0.5), 0.5});
  EXPECT_NEAR(f.map_base().x, 4.02, 1e-9);
}

TEST(FusionFilter, TooOldFixesAndYawFixes) {
  FusionParams cfg;
  cfg.history_length_s = 1.0;
  FusionFilter f(cfg);
  f.set_pose(0.0, Pose2D{0, 0, 0.5}, Eigen::Vector3d(1e-2, 1e-2, 0.1).asDiagonal());
  for (int i = 0; i <= 150; ++i) f.add_odometry(0.02 * i, Pose2D{0.01 * i, 0, 0});
  EXPECT_EQ(f.add_position_fix(0.5, Eigen::Vector3d(0, 0, 1.65), Eigen::Matrix3d::Identity() * 1e-3),
            FusionFilter::FixResult::kRejectedTooOld);
  EXPECT_EQ(f.stats().fixes_rejected_too_old, 1u);
  const double var_before = f.pose_covariance()(2, 2);
  EXPECT_EQ(f.add_yaw_fix(2.9, 0.6, 0.01 * 0.01), FusionFilter::FixResult::kAccepted);
  EXPECT_LT(f.pose_covariance()(2, 2), 0.1 * var_before);
  EXPECT_NEAR(f.map_base().yaw, 0.6, 0.01);
  // map -> odom (+) odom -> base_link = map -> base_link.
  const Pose2D recomposed = compose(f.map_odom(), f.odom_base());
  EXPECT_NEAR(recomposed.x, f.map_base().x, 1e-12);
  EXPECT_NEAR(recomposed.y, f.map_base().y, 1e-12);
  EXPECT_NEAR(recomposed.yaw, f.map_base().yaw, 1e-12);
}

namespace {

// Noise-free straight drive at 0.2 m/s along x from (1, 0), yaw 0 (the filter's default initial yaw).
constexpr double kSpeed = 0.2;
Pose2D straight_truth(double t) { return {1.0 + kSpeed * t, 0.0, 0.0}; }
Eigen::Vector3d marker_fix(double t) { return {1.0 + kSpeed * t, 0.0, 1.65}; }
const Eigen::Matrix3d kFixCov = Eigen::Vector3d(1e-6, 1e-6, 1e-6).asDiagonal();

}  // namespace

// The first fix usually arrives after newer odometry (camera latency): the filter must start at
// the fix's own time and re-apply the odometry since, not pin the fix to the newest odometry
// (which left the demo's fused track a constant speed x latency behind for seconds).
TEST(FusionFilter, LateFirstFixStartsTheFilterAtItsOwnTime) {
  RobotParams robot;
  FusionParams cfg;
  cfg.robot = robot;
  FusionFilter f(cfg);
  const double latency_s = 0.3;
  int accepted = 0, rejected = 0;
  for (int i = 0; i <= 150; ++i) {  // odometry at 50 Hz for 3 s, fixes at 10 Hz from t = 1 s
    const double t = i * 0.02;
    f.add_odometry(t, Pose2D{kSpeed * t, 0.0, 0.0});  // odom starts at the origin
    const double t_fix = t - latency_s;
    if (i % 5 == 0 && t_fix >= 1.0 - 1e-9) {
      const auto r = f.add_position_fix(t_fix, marker_fix(t_fix), kFixCov);
      if (t_fix < 1.0 + 1e-9) {
        EXPECT_EQ(r, FusionFilter::FixResult::kInitialized);
      } else if (r == FusionFilter::FixResult::kAccepted || r == FusionFilter::FixResult::kInitialized) {
        ++accepted;
      } else {
        ++rejected;
      }
    }
  }
  EXPECT_EQ(rejected, 0);
  EXPECT_GE(accepted, 5);
  ASSERT_TRUE(f.initialized());
  EXPECT_NEAR(f.time(), 3.0, 1e-9);
  const Eigen::Vector3d e = error(straight_truth(3.0), f.map_base());
  EXPECT_LT(e.head<2>().norm(), 1e-4) << e.transpose();
  // map -> odom: odom started at the robot's start pose (1, 0).
  EXPECT_NEAR(f.map_odom().x, 1.0, 1e-4);
}

// A wrong first fix (e.g. through a stale camera calibration) makes every later, correct fix fail
// the gate; after reinitialize_after_rejections of them the filter restarts from the fixes.
TEST(FusionFilter, PersistentGateFailuresReinitializeThePosition) {
  for (const int after : {20, 0}) {
    FusionParams cfg;
    cfg.reinitialize_after_rejections = after;
    cfg.initial_yaw_std_rad = 0.01;
    cfg.yaw_from_motion_baseline_m = 0.0;  // the yaw guess is right: only the gate mechanism acts
    FusionFilter f(cfg);
    f.add_odometry(0.0, Pose2D{});
    Eigen::Vector3d wrong = marker_fix(0.0);
    wrong.x() += 0.1;
    ASSERT_EQ(f.add_position_fix(0.0, wrong, kFixCov), FusionFilter::FixResult::kInitialized);
    for (int i = 1; i <= 150; ++i) {
      const double t = i * 0.02;
      f.add_odometry(t, Pose2D{kSpeed * t, 0.0, 0.0});
      if (i % 5 == 0) f.add_position_fix(t, marker_fix(t), kFixCov);
    }
    const double err = error(straight_truth(3.0), f.map_base()).head<2>().norm();
    if (after > 0) {
      EXPECT_EQ(f.stats().reinitializations, 1u);
      EXPECT_EQ(f.stats().fixes_rejected_outlier, static_cast<uint64_t>(after - 1));
      EXPECT_LT(err, 1e-3);
    } else {
      EXPECT_EQ(f.stats().reinitializations, 0u);
      EXPECT_GT(err, 0.05);  // never recovers: the option is what makes the difference
    }
  }
}

// Started from the first fix with the yaw unknown (initial_yaw_std_rad = pi, the robot heading
// 2 rad away from the initial guess): the fixes along the drive make yaw observable and the
// filter converges instead of gating every fix out.
TEST(FusionFilter, UnknownInitialYawConvergesFromTheFixes) {
  RobotParams robot;
  for (const double start_yaw : {2.0, -2.8, 0.9}) {
    syn::RunParams rc;
    rc.duration_s = 20.0;
    rc.fix_sigma_xy_m = 0.005;
    rc.fix_sigma_z_m = 0.01;
    rc.start = Pose2D{1.0, 1.0, start_yaw};
    const auto run = syn::simulate(robot, rc);
    FusionParams cfg;
    cfg.initial_yaw_rad = 0.0;
    cfg.initial_yaw_std_rad = M_PI;
    cfg.robot = robot;
    EvaluationOptions opt;
    opt.initialize_from_truth = false;
    opt.keep_trajectory = true;
    const auto rec = syn::to_records(run);
    const FusionEvaluation res = evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth, opt);
    ASSERT_FALSE(res.trajectory.empty());
    const auto& last = res.trajectory.back();
    std::cout << "start yaw " << start_yaw << ": fused RMS " << res.fused_rms_m << " m, max " << res.fused_max_m
              << " m, rejected " << res.stats.fixes_rejected_outlier << ", reinit " << res.stats.reinitializations
              << std::endl;
    EXPECT_EQ(res.stats.yaw_initializations, 1u);
    // Until then (~0.1 m of travel) the fixes re-seed the position, so even the start-up transient
    // stays near the fixes: the whole 20 s RMS within 2 cm (a plain EKF: 24-27 mm RMS, 0.5 m max).
    EXPECT_LT(res.fused_rms_m, 0.02) << "start yaw " << start_yaw;
    EXPECT_LT(std::abs(wrap_angle(last.truth.yaw - last.fused.yaw)), 0.05) << "start yaw " << start_yaw;
    EXPECT_LT(std::hypot(last.truth.x - last.fused.x, last.truth.y - last.fused.y), 0.01) << "start yaw " << start_yaw;
  }
}

// Before the yaw is known each fix re-seeds the position. A single view is poor along its ray
// (here 30 mm against 2 mm across): the fixes of two cameras looking across each other are
// combined, so the robot standing still is placed within a few mm where any one view is ~30 mm
// off. A fix far from all before it is dropped; a run of them (the robot carried away) starts over.
TEST(FusionFilter, BeforeTheYawTheFixesAreCombined) {
  FusionParams cfg;
  FusionFilter f(cfg);
  const Eigen::Vector3d marker(1.0, 2.0, 1.65);
  Eigen::Matrix3d along_x = Eigen::Vector3d(0.03 * 0.03, 0.002 * 0.002, 1e-4).asDiagonal();
  Eigen::Matrix3d along_y = Eigen::Vector3d(0.002 * 0.002, 0.03 * 0.03, 1e-4).asDiagonal();
  std::mt19937 rng(21);
  std::normal_distribution<double> n01;
  double raw_sq = 0.0;
  int fixes = 0;
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.02 * k;
    f.add_odometry(t, Pose2D{0.0, 0.0, 0.0});  // standing still
    if (k % 5 != 4) continue;
    const bool x_ray = (k / 5) % 2 == 0;
    const Eigen::Vector3d e = x_ray ? Eigen::Vector3d(0.03 * n01(rng), 0.002 * n01(rng), 0.0)
                                    : Eigen::Vector3d(0.002 * n01(rng), 0.03 * n01(rng), 0.0);
    raw_sq += e.head<2>().squaredNorm();
    ++fixes;
    const auto r = f.add_position_fix(t - 0.04, marker + e, x_ray ? along_x : along_y, false);  // 40 ms late
    EXPECT_TRUE(r == FusionFilter::FixResult::kInitialized || r == FusionFilter::FixResult::kAccepted);
  }
  ASSERT_TRUE(f.initialized());
  EXPECT_EQ(f.stats().yaw_initializations, 0u);  // no motion, no yaw
  const double raw_rms = std::sqrt(raw_sq / fixes);
  const double err = std::hypot(f.map_base().x - marker.x(), f.map_base().y - marker.y());
  std::cout << fixes << " fixes, each " << raw_rms * 1e3 << " mm RMS off; combined " << err * 1e3 << " mm, sd "
            << std::sqrt(f.pose_covariance()(0, 0)) * 1e3 << " / " << std::sqrt(f.pose_covariance()(1, 1)) * 1e3
            << " mm" << std::endl;
  EXPECT_GT(raw_rms, 0.015);
  EXPECT_LT(err, 0.004);
  EXPECT_LT(f.pose_covariance()(0, 0), 0.002 * 0.002);
  EXPECT_LT(f.pose_covariance()(1, 1), 0.002 * 0.002);
  // One view far outside the combined estimate is dropped; reinitialize_after_rejections of them
  // in a row (the robot carried 1 m away) start it over there.
  const Eigen::Vector3d carried = marker + Eigen::Vector3d(1.0, 0.0, 0.0);
  for (int k = 0; k < cfg.reinitialize_after_rejections; ++k) {
    const double t = 2.02 + 0.05 * k;
    f.add_odometry(t + 0.04, Pose2D{0.0, 0.0, 0.0});
    const auto r = f.add_position_fix(t, carried, along_x, false);
    if (k + 1 < cfg.reinitialize_after_rejections) {
      EXPECT_EQ(r, FusionFilter::FixResult::kRejectedOutlier) << k;
      EXPECT_LT(std::hypot(f.map_base().x - marker.x(), f.map_base().y - marker.y()), 0.004) << k;
    } else {
      EXPECT_EQ(r, FusionFilter::FixResult::kAccepted);
    }
  }
  EXPECT_NEAR(f.map_base().x, carried.x(), 1e-6);
  EXPECT_NEAR(f.map_base().y, carried.y(), 1e-6);
}

// The yaw from the first 0.1 m of motion is fitted to every fix since the start, each with its
// covariance, not taken from two of them. Two cameras look across each other: each fix is 30 mm
// off along its ray (2 mm across), so two fixes 0.1 m apart give the heading only to ~25 degrees.
// The fit gives it within 3 degrees, and one fix 0.1 m off among them does not move it.
TEST(FusionFilter, TheYawFromMotionFitsEveryFixAndDropsAnOutlier) {
  const Eigen::Matrix3d along_x = Eigen::Vector3d(0.03 * 0.03, 0.002 * 0.002, 1e-4).asDiagonal();
  const Eigen::Matrix3d along_y = Eigen::Vector3d(0.002 * 0.002, 0.03 * 0.03, 1e-4).asDiagonal();
  for (const double heading : {0.7, -2.2, 2.9}) {
    FusionParams cfg;
    FusionFilter f(cfg);
    std::mt19937 rng(7);
    std::normal_distribution<double> n01;
    const double speed_mps = 0.16;
    const Eigen::Vector2d start(1.0, -0.5), direction(std::cos(heading), std::sin(heading));
    int fixes = 0;
    for (int k = 0; k <= 200 && f.stats().yaw_initializations == 0; ++k) {
      const double t = 0.01 * k;
      f.add_odometry(t, Pose2D{speed_mps * t, 0.0, 0.0});  // odom: straight along its x axis
      if (k % 2 != 1 || k < 3) continue;
      const double t_fix = t - 0.02;
      const bool x_ray = (k / 2) % 2 == 0;
      Eigen::Vector2d e = x_ray ? Eigen::Vector2d(0.03 * n01(rng), 0.002 * n01(rng))
                                : Eigen::Vector2d(0.002 * n01(rng), 0.03 * n01(rng));
      if (fixes == 12) e = Eigen::Vector2d(0.07, -0.07);  // the outlier
      const Eigen::Vector2d p = start + speed_mps * t_fix * direction + e;
      f.add_position_fix(t_fix, Eigen::Vector3d(p.x(), p.y(), 1.65), x_ray ? along_x : along_y, false);
      ++fixes;
    }
    ASSERT_EQ(f.stats().yaw_initializations, 1u) << "heading " << heading;
    const double yaw_error = wrap_angle(f.map_base().yaw - heading);
    std::cout << "heading " << heading << ": yaw from " << fixes << " fixes, " << yaw_error * 180.0 / M_PI
              << " deg off, sd " << std::sqrt(f.pose_covariance()(2, 2)) * 180.0 / M_PI << " deg" << std::endl;
    EXPECT_LT(std::abs(yaw_error), 3.0 * M_PI / 180.0) << "heading " << heading;
    EXPECT_GT(f.pose_covariance()(2, 2), yaw_error * yaw_error / 16.0) << "heading " << heading;  // within 4 sd
  }
}

// Wheels 1.5 % long and 1 % short (a worn tyre, a load): the filter estimates both scales from the
// fixes, and then bridges a 10 s stretch without fixes with a fraction of the drift of the filter
// that takes the whole error as random slip.
TEST(FusionFilter, EstimatesEachWheelsScaleErrorAndBridgesGapsWithIt) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 1e-6;  // the truth's random slip
  syn::RunParams rc;
  rc.duration_s = 70.0;
  rc.fix_sigma_xy_m = 0.003;
  rc.wheel_scale_errors = Eigen::Vector2d(0.015, -0.010);
  rc.gap_from_s = 60.0;
  rc.gap_until_s = 80.0;
  const auto run = syn::simulate(robot, rc);
  const auto rec = syn::to_records(run);

  auto run_filter = [&](bool estimate_scale, Eigen::Vector2d* scales, Eigen::Vector2d* scale_std) {
    FusionParams cfg;
    cfg.robot = robot;
    cfg.estimate_wheel_scale = estimate_scale;
    cfg.robot.noise.scale_std = 0.02;
    // Without scale states the random slip has to cover a scale error of ~1 %: 1e-4 m^2/m per
    // wheel is (1 cm)^2 per metre, the drift a 1 % scale gives over 1 m.
    if (!estimate_scale) cfg.robot.noise.slip_variance_m2_per_m = 1e-4;
    EvaluationOptions opt;
    opt.keep_trajectory = true;
    const FusionEvaluation ev = evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth, opt);
    if (scales) *scales = ev.wheel_scale_errors;
    if (scale_std) *scale_std = ev.wheel_scale_std;
    return ev.trajectory.back();  // 10 s after the last fix
  };
  Eigen::Vector2d scales, scale_std;
  const EvaluatedSample with = run_filter(true, &scales, &scale_std);
  const EvaluatedSample without = run_filter(false, nullptr, nullptr);
  const double err_with = std::hypot(with.truth.x - with.fused.x, with.truth.y - with.fused.y);
  const double err_without = std::hypot(without.truth.x - without.fused.x, without.truth.y - without.fused.y);
  std::cout << "wheel scales " << scales.transpose() << " (sd " << scale_std.transpose() << "), truth "
            << rc.wheel_scale_errors.transpose() << "; 10 s without fixes: " << err_with << " m with the scales, "
            << err_without << " m without" << std::endl;
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(scales[i], rc.wheel_scale_errors[i], 0.002) << "wheel " << i;
    EXPECT_LT(std::abs(scales[i] - rc.wheel_scale_errors[i]), 3.0 * scale_std[i] + 1e-4) << "wheel " << i;
    EXPECT_LT(scale_std[i], 0.005) << "wheel " << i;  // learnt, not the 0.02 prior
  }
  EXPECT_LT(err_with, 0.3 * err_without);
}
