// Camera observations as projection updates of the fusion EKF, against the synthetic drive's truth:
// the marker projection's Jacobian against finite differences, the single-view fix against its
// closed form and a Monte Carlo of its covariance, late observations equal on-time ones, one camera
// alone keeps the pose, per-camera time offsets converge, and the filter stays consistent (NEES)
// when every camera runs on its own clock.
#include "multicam_localization/motion/camera_observation.hpp"
#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/motion/fusion_filter.hpp"
#include "synthetic_cameras.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

using namespace mcl::motion;
namespace syn = mcl::motion::synthetic;

namespace {

CameraModel test_camera(double radius_m) {
  Eigen::Matrix3d K;
  K << 900.0, 0.0, 630.0, 0.0, 905.0, 370.0, 0.0, 0.0, 1.0;
  CameraModel m;
  m.name = "cam";
  m.camera = mcl::camera::PinholeCamera(K, mcl::camera::Distortion::from_vector({-0.2, 0.08, 0.001, -0.0005, -0.01}),
                                        1280, 720);
  m.T_map_camera = mcl::geometry::look_at(Eigen::Vector3d(-1.5, -2.0, 3.0), Eigen::Vector3d(1.0, 0.5, 1.0));
  m.marker_radius_m = radius_m;
  return m;
}

syn::Run drive(const RobotParams& robot, double duration_s, unsigned seed) {
  syn::RunParams rc;
  rc.duration_s = duration_s;
  rc.seed = seed;
  return syn::simulate(robot, rc);
}

FusionInputs inputs_of(const syn::Run& run, const syn::CameraRun& cams) {
  const auto rec = syn::to_records(run);
  FusionInputs in;
  in.ticks = rec.ticks;
  in.truth = rec.truth;
  in.cameras = cams.cameras;
  in.observations = cams.observations;
  return in;
}

}  // namespace

TEST(ProjectMarker, JacobianMatchesFiniteDifferences) {
  const Eigen::Vector3d offset(0.05, -0.03, 1.2);
  for (const double radius : {0.0, 0.06}) {
    const CameraModel cam = test_camera(radius);
    for (const Eigen::Vector3d pose :
         {Eigen::Vector3d(1.0, 0.5, 0.3), Eigen::Vector3d(0.2, 1.4, -2.0), Eigen::Vector3d(2.0, -0.3, 3.0)}) {
      const auto p = project_marker(cam, offset, pose.x(), pose.y(), pose.z());
      ASSERT_TRUE(p);
      ASSERT_TRUE(cam.camera.in_image(p->pixel));
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d[k] = 1e-6;
        const auto a = project_marker(cam, offset, pose.x() + d.x(), pose.y() + d.y(), pose.z() + d.z());
        const auto b = project_marker(cam, offset, pose.x() - d.x(), pose.y() - d.y(), pose.z() - d.z());
        const Eigen::Vector2d fd = (a->pixel - b->pixel) / 2e-6;
        EXPECT_LT((fd - p->J_pose.col(k)).norm(), 1e-4 * (1.0 + fd.norm())) << "radius " << radius << " column " << k;
      }
      // The point Jacobian: a small move of the marker point itself.
      const Eigen::Vector3d dp(1e-4, -2e-4, 1.5e-4);
      const auto moved = project_marker(cam, offset + dp, pose.x(), pose.y(), pose.z());
      const Eigen::Matrix2d R = Eigen::Rotation2Dd(pose.z()).toRotationMatrix();
      const Eigen::Vector3d dp_map(R(0, 0) * dp.x() + R(0, 1) * dp.y(), R(1, 0) * dp.x() + R(1, 1) * dp.y(), dp.z());
      EXPECT_LT((moved->pixel - p->pixel - p->J_point * dp_map).norm(), 1e-3);
    }
  }
}

TEST(SingleViewFix, RecoversThePointAndItsCovariance) {
  const CameraModel cam = test_camera(0.0);
  const Eigen::Vector3d truth(1.2, 0.4, 1.65);
  const auto pixel = cam.camera.project(cam.T_map_camera.inverse() * truth);
  ASSERT_TRUE(pixel);
  const Eigen::Matrix2d cov = Eigen::Vector2d(0.64, 0.25).asDiagonal();
  const auto fix = marker_from_single_view(cam, *pixel, cov, truth.z(), 0.0);
  ASSERT_TRUE(fix);
  EXPECT_LT((fix->p_map - truth).norm(), 1e-9);
  // Monte Carlo of the pixel noise: the sample covariance of the points matches the propagated one.
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::Matrix2d sample = Eigen::Matrix2d::Zero();
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d noisy = *pixel + Eigen::Vector2d(0.8 * n01(rng), 0.5 * n01(rng));
    const auto f = marker_from_single_view(cam, noisy, cov, truth.z(), 0.0);
    ASSERT_TRUE(f);
    const Eigen::Vector2d e = f->p_map.head<2>() - truth.head<2>();
    sample += e * e.transpose() / n;
  }
  const Eigen::Matrix2d predicted = fix->cov_m2.topLeftCorner<2, 2>();
  EXPECT_NEAR(sample.trace() / predicted.trace(), 1.0, 0.08);
  EXPECT_NEAR(fix->cov_m2(2, 2), 0.0, 1e-15);  // the height is given
  // A ray that points above the plane (camera below the marker, looking up) has no fix.
  CameraModel low = cam;
  low.T_map_camera = mcl::geometry::look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(3, 0, 0.8));
  EXPECT_FALSE(marker_from_single_view(low, Eigen::Vector2d(640, 100), cov, 0.2));
}

// One camera alone: the marker's known height turns its pixel into a position; the fused error
// stays far below dead reckoning on a slippery floor.
TEST(CameraFusion, OneCameraAloneKeepsThePose) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-4;
  const auto run = drive(robot, 30.0, 11);
  auto cameras = syn::cameras_around(run, robot, 1);
  const auto cams = syn::observe(run, robot, cameras, {syn::CameraClock{}}, 0.5, 3);
  ASSERT_GT(cams.observations.size(), 250u);
  FusionParams cfg;
  cfg.robot = robot;
  const FusionEvaluation ev = evaluate_fusion(cfg, inputs_of(run, cams));
  std::cout << "one camera: fused " << ev.fused_rms_m * 1000 << " mm, odometry " << ev.odometry_rms_m * 1000 << " mm"
            << std::endl;
  EXPECT_LT(ev.fused_rms_m, 0.01);
  EXPECT_LT(ev.fused_rms_m, 0.2 * ev.odometry_rms_m);
  ASSERT_EQ(ev.cameras.size(), 1u);
  EXPECT_GT(ev.cameras[0].stats.accepted, 0.95 * ev.cameras[0].stats.received);
}

// An observation delivered after later odometry is inserted at its own instant and gives the state
// of one delivered as soon as the odometry covered it.
TEST(CameraFusion, LateObservationsEqualOnTimeOnes) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-4;
  const auto run = drive(robot, 10.0, 4);
  const std::vector<syn::CameraClock> clocks = {{0.0, 0.1, 0.0, 0.0}, {0.037, 0.1, 0.0, 0.0}};
  const auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 2), clocks, 0.5, 9);
  auto make = [&]() {
    FusionParams cfg;
    cfg.robot = robot;
    FusionFilter f(cfg);
    for (const auto& c : cams.cameras) f.add_camera(c.model, c.timing);
    f.set_pose(0.0, run.truth[0], Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal());
    return f;
  };
  std::vector<size_t> order(cams.observations.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return cams.observations[a].stamp_s < cams.observations[b].stamp_s; });
  auto play = [&](FusionFilter& f, double delay_s) {
    DiffDriveOdometry odom(robot);
    size_t next = 0;
    for (const auto& tk : run.ticks) {
      odom.update(tk.t, tk.left, tk.right);
      f.add_odometry(tk.t, odom.pose());
      while (next < order.size() && cams.observations[order[next]].stamp_s + delay_s <= tk.t) {
        const auto& ob = cams.observations[order[next++]];
        f.add_camera_observation(ob.camera, ob.stamp_s, ob.pixel_px, ob.cov_px2);
      }
    }
  };
  FusionFilter on_time = make(), late = make();
  // "On time": as soon as the next odometry sample (20 ms) covers the frame, whatever the
  // offset's estimate; "late": 0.3 s after, with 15 more odometry samples in between.
  play(on_time, 0.021);
  play(late, 0.3);
  ASSERT_GT(on_time.camera_stats(0).accepted + on_time.camera_stats(1).accepted, 150u);
  // Observations end 0.3 s before the drive: both filters have had every one of them.
  EXPECT_LT((late.state() - on_time.state()).norm(), 1e-9);
  EXPECT_LT((late.covariance() - on_time.covariance()).norm(), 1e-12);
  EXPECT_NEAR(late.time_offset_s(1), on_time.time_offset_s(1), 1e-12);
}

// Stamps 35 ms late, 20 ms early, 50 ms late and exact, all four starting from 0: the offsets are
// states of the filter, found from the innovations with the odometry's clock as the reference.
// Differences between cameras are sharp; their common part is seen only through the odometry
// (a common delay looks like the robot being a little behind), so its sd is wider, and honest.
TEST(TimeOffset, ConvergesOnASyntheticSequence) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 1e-5;
  const auto run = drive(robot, 40.0, 21);
  const std::vector<double> offsets = {0.035, -0.020, 0.050, 0.0};
  std::vector<syn::CameraClock> clocks;
  for (size_t c = 0; c < offsets.size(); ++c) clocks.push_back({0.025 * c, 0.1, offsets[c], 0.0, 0.06});
  const auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 4), clocks, 0.5, 17);
  FusionParams cfg;
  cfg.robot = robot;
  const FusionEvaluation ev = evaluate_fusion(cfg, inputs_of(run, cams));
  ASSERT_EQ(ev.cameras.size(), 4u);
  for (size_t c = 0; c < offsets.size(); ++c) {
    const auto& cam = ev.cameras[c];
    std::cout << cam.name << ": offset " << cam.time_offset_s * 1000 << " ms (truth " << offsets[c] * 1000 << ", sd "
              << cam.time_offset_std_s * 1000 << ")" << std::endl;
    EXPECT_LT(cam.time_offset_std_s, 0.006) << cam.name;  // from 100 ms at the start
    EXPECT_LT(std::abs(cam.time_offset_s - offsets[c]), 3.0 * cam.time_offset_std_s) << cam.name;
    if (c > 0) {
      const double relative = cam.time_offset_s - ev.cameras[0].time_offset_s;
      EXPECT_NEAR(relative, offsets[c] - offsets[0], 0.002) << cam.name << " relative to " << ev.cameras[0].name;
    }
  }
  std::cout << "fused " << ev.fused_rms_m * 1000 << " mm" << std::endl;
  EXPECT_LT(ev.fused_rms_m, 0.003);
}

// A wheel driver that stalls now and then and delivers its backlog at once (as sim_lab's 50 Hz timer
// does on a loaded host): gaps of 40-140 ms, then samples 0.1 ms apart, each with +-2 ticks of counter
// noise. The velocity over such a gap is noise, the one over the interval before a stall lags by
// half of it, and the frames seen in a stall are predicted past the newest odometry. With (v, w)
// over min_velocity_interval_s on the interval around each measurement, and the frames of a stall
// re-applied once its samples arrive, the six drives come out as with a steady driver: the
// stalling-minus-steady shared offset error 0.6 ms RMS over the drives, fused 0.98x. With only the
// velocity rules: 5.1 ms and 1.07x; the filter before them (each interval, the one before, frames
// extrapolated once): 15.6 ms (errors of -15 to +22 ms) and 1.7x. The recorded demo's offsets were
// all ~13 ms off that way (docs/time-sync.md).
TEST(TimeOffset, AStallingWheelDriverDoesNotBiasTheOffsets) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 1e-5;
  const std::vector<double> offsets = {0.035, -0.020, 0.050, 0.0};
  std::vector<syn::CameraClock> clocks;
  for (size_t c = 0; c < offsets.size(); ++c) clocks.push_back({0.025 * c, 0.1, offsets[c], 0.0, 0.06});
  double difference_s2 = 0.0, ratio_sum = 0.0;
  int drives = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    syn::RunParams rc;
    rc.duration_s = 40.0;
    rc.seed = seed;
    rc.tick_rate_hz = 10000.0;  // counters every 0.1 ms: the driver samples them whenever it runs
    rc.fix_rate_hz = 1.0;
    const auto run = syn::simulate(robot, rc);
    const auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 4), clocks, 0.5, 17 + seed);
    std::mt19937 rng(5 + seed);
    std::uniform_int_distribution<int> tick_noise(-2, 2);
    std::uniform_real_distribution<double> u01;
    auto sample = [&](size_t i) {
      const auto& k = run.ticks.at(i);
      auto noisy = [&](int32_t v) {
        return static_cast<int32_t>(static_cast<uint32_t>(static_cast<int64_t>(v) + tick_noise(rng)));
      };
      return TickRecord{k.t, noisy(k.left), noisy(k.right)};
    };
    // Steady: every 20 ms. Stalling: 1 period in 8 starts a stall of 2-6 periods, then each missed
    // sample is taken 0.1 ms after the one before.
    std::vector<TickRecord> steady, stalling;
    const size_t period = 200;
    for (size_t i = 0; i < run.ticks.size(); i += period) steady.push_back(sample(i));
    for (size_t i = 0; i < run.ticks.size();) {
      if (u01(rng) < 0.125) {
        const size_t missed = 2 + static_cast<size_t>(5 * u01(rng));
        for (size_t m = 1; m <= missed && i + missed * period + m < run.ticks.size(); ++m)
          stalling.push_back(sample(i + missed * period + m));
        i += (missed + 1) * period;
      } else {
        stalling.push_back(sample(i));
        i += period;
      }
    }
    std::vector<TruthRecord> truth;
    for (size_t i = 0; i < run.t.size(); i += 10) truth.push_back({run.t[i], run.truth[i]});
    auto evaluate = [&](const std::vector<TickRecord>& ticks) {
      FusionInputs in;
      in.ticks = ticks;
      in.truth = truth;
      in.cameras = cams.cameras;
      in.observations = cams.observations;
      FusionParams cfg;
      cfg.robot = robot;
      const FusionEvaluation ev = evaluate_fusion(cfg, in);
      double sum = 0.0;
      for (size_t c = 0; c < offsets.size(); ++c) sum += ev.cameras[c].time_offset_s - offsets[c];
      return std::make_pair(sum / offsets.size(), ev.fused_rms_m);
    };
    const auto [steady_error_s, steady_rms_m] = evaluate(steady);
    const auto [stalling_error_s, stalling_rms_m] = evaluate(stalling);
    std::cout << "drive " << seed << ": shared offset error steady " << steady_error_s * 1000 << " ms, stalling "
              << stalling_error_s * 1000 << " ms; fused " << steady_rms_m * 1000 << " / " << stalling_rms_m * 1000
              << " mm" << std::endl;
    difference_s2 += std::pow(stalling_error_s - steady_error_s, 2);
    ratio_sum += stalling_rms_m / steady_rms_m;
    ++drives;
  }
  const double difference_rms_s = std::sqrt(difference_s2 / drives), mean_ratio = ratio_sum / drives;
  std::cout << "stalling - steady shared offset error: " << difference_rms_s * 1000 << " ms RMS; fused " << mean_ratio
            << "x" << std::endl;
  EXPECT_LT(difference_rms_s, 0.003);
  EXPECT_LT(mean_ratio, 1.15);
}

// Free-running cameras: random phases, clock offsets, one camera stamped on receipt with 15 ms
// jitter, drops. The filter's covariance must stay honest: NEES per degree of freedom in [0.5, 2]
// averaged over runs, and the receipt-stamped camera's jitter is found.
TEST(CameraFusion, NeesConsistentUnderFreeRunningTiming) {
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-5;
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u01;
  double nees_sum = 0.0, rms_sum = 0.0, jitter_sum = 0.0;
  const int runs = 6;
  for (int r = 0; r < runs; ++r) {
    const auto run = drive(robot, 40.0, 300 + r);
    std::vector<syn::CameraClock> clocks;
    for (int c = 0; c < 4; ++c) {
      syn::CameraClock k;
      k.phase_s = 0.1 * u01(rng);
      k.period_s = 0.1 * (1.0 + 1e-4 * (2.0 * u01(rng) - 1.0));
      k.latency_s = 0.04;
      k.drop_probability = 0.01;
      if (c == 1) {
        k.stamp_offset_s = 0.04;  // receipt stamps: the latency, with its jitter
        k.stamp_jitter_s = 0.015;
      } else {
        k.stamp_offset_s = 0.05 * (2.0 * u01(rng) - 1.0);
      }
      clocks.push_back(k);
    }
    const auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 4), clocks, 0.5, 500 + r);
    FusionParams cfg;
    cfg.robot = robot;
    EvaluationOptions options;
    options.nees_skip_s = 15.0;  // past the offsets' convergence
    const FusionEvaluation ev = evaluate_fusion(cfg, inputs_of(run, cams), options);
    nees_sum += ev.nees_mean;
    rms_sum += ev.fused_rms_m;
    jitter_sum += ev.cameras[1].jitter_s;
    for (int c = 0; c < 4; ++c)
      EXPECT_LT(std::abs(ev.cameras[c].time_offset_s - clocks[c].stamp_offset_s), 3.0 * ev.cameras[c].time_offset_std_s)
          << "run " << r << " camera " << c;
  }
  const double nees_per_dof = nees_sum / runs / 3.0;
  std::cout << "free-running: NEES/dof " << nees_per_dof << ", fused RMS " << rms_sum / runs * 1000 << " mm, jitter "
            << jitter_sum / runs * 1000 << " ms (truth 15)" << std::endl;
  EXPECT_GT(nees_per_dof, 0.5);
  EXPECT_LT(nees_per_dof, 2.0);
  EXPECT_NEAR(jitter_sum / runs, 0.015, 0.006);
  EXPECT_LT(rms_sum / runs, 0.004);
}

TEST(StampJitterEstimator, RefusesBadConfigIgnoresAStillMarkerAndFindsTheJitter) {
  TimeOffsetParams bad;
  bad.initial_std_s = 0.0;
  EXPECT_THROW(StampJitterEstimator{bad}, std::invalid_argument);
  StampJitterEstimator e;
  EXPECT_FALSE(e.update(Eigen::Vector2d(3, 0), Eigen::Matrix2d::Identity(), Eigen::Vector2d(1.0, 0.0)));
  EXPECT_EQ(e.samples(), 0);
  EXPECT_DOUBLE_EQ(e.jitter_s(), 0.0);
  // The marker's image moves at 200 px/s; each frame's stamp is off by N(0, 12 ms) and the pixel
  // noise is 0.3 px: the innovation is -u * jitter + noise.
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  const Eigen::Vector2d u(160.0, -120.0);
  const Eigen::Matrix2d S = 0.09 * Eigen::Matrix2d::Identity();
  double sum = 0.0;
  int n = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector2d r = -u * 0.012 * n01(rng) + 0.3 * Eigen::Vector2d(n01(rng), n01(rng));
    e.update(r, S, u);
    if (i >= 1000) {
      sum += e.jitter_s();
      ++n;
    }
  }
  EXPECT_NEAR(sum / n, 0.012, 0.0015);
}

// One observation in seven is another blob of the marker's colour, 50-300 px off in any direction
// (the lab appearance's jacket): the estimate still finds 12 ms of jitter, and 0 where there is none.
TEST(StampJitterEstimator, OtherBlobsDoNotReadAsJitter) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  const Eigen::Vector2d u(160.0, -120.0);
  const Eigen::Matrix2d S = 0.09 * Eigen::Matrix2d::Identity();
  for (const double truth_s : {0.012, 0.0}) {
    StampJitterEstimator e;
    double sum = 0.0, worst = 0.0;
    int n = 0;
    for (int i = 0; i < 3000; ++i) {
      Eigen::Vector2d r = -u * truth_s * n01(rng) + 0.3 * Eigen::Vector2d(n01(rng), n01(rng));
      if (i % 7 == 3) {
        const double angle = 2.0 * M_PI * u01(rng);
        r = (50.0 + 250.0 * u01(rng)) * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      }
      e.update(r, S, u);
      if (i >= 1000) {
        sum += e.jitter_s();
        worst = std::max(worst, e.jitter_s());
        ++n;
      }
    }
    if (truth_s > 0.0) {
      EXPECT_NEAR(sum / n, truth_s, 0.002);
    } else {
      // Only a blob within 3 sigma of the motion's line and within 3 x max_jitter_s of motion could pass.
      EXPECT_LT(sum / n, 0.004);
    }
    EXPECT_LT(worst, 0.03) << "truth " << truth_s;
  }
}

// A warm start (~time_offsets_file's jitter_s): the estimate starts at the saved jitter, weights the
// camera's observations by it from the first one, and still learns the camera's jitter now.
TEST(StampJitterEstimator, StartsFromASavedJitterAndStillLearns) {
  TimeOffsetParams bad;
  bad.initial_jitter_s = 0.2;  // above max_jitter_s (0.1)
  EXPECT_THROW(StampJitterEstimator{bad}, std::invalid_argument);
  bad.initial_jitter_s = -0.01;
  EXPECT_THROW(StampJitterEstimator{bad}, std::invalid_argument);
  TimeOffsetParams saved;
  saved.initial_jitter_s = 0.02;
  StampJitterEstimator e(saved);
  EXPECT_DOUBLE_EQ(e.jitter_s(), 0.02);
  const Eigen::Vector2d u(160.0, -120.0);
  EXPECT_TRUE(e.pixel_covariance(u).isApprox(0.0004 * u * u.transpose()));
  // The camera is steady now: the stamps are exact, the pixel noise 0.3 px.
  std::mt19937 rng(9);
  std::normal_distribution<double> n01;
  const Eigen::Matrix2d S = 0.09 * Eigen::Matrix2d::Identity();
  for (int i = 0; i < 1000; ++i) e.update(0.3 * Eigen::Vector2d(n01(rng), n01(rng)), S, u);
  EXPECT_LT(e.jitter_s(), 0.004);
  // The filter gives each camera's estimator its own start.
  FusionFilter filter{FusionParams{}};
  CameraModel model = test_camera(0.0);
  model.name = "cam1";
  const int warm = filter.add_camera(model, saved);
  model.name = "cam2";
  const int cold = filter.add_camera(model, TimeOffsetParams{});
  EXPECT_DOUBLE_EQ(filter.stamp_jitter_s(warm), 0.02);
  EXPECT_DOUBLE_EQ(filter.stamp_jitter_s(cold), 0.0);
}

TEST(PixelNoiseScaleEstimator, FindsTheScaleAcrossTheMotionDespiteJitterAndOutliers) {
  PixelNoiseParams bad;
  bad.min_scale = 0.0;
  EXPECT_THROW(PixelNoiseScaleEstimator{bad}, std::invalid_argument);
  // The detector claims 0.4 px per axis; the true noise is 0.2 px (scale 0.25). The state adds
  // 0.1 px, the stamps 20 ms of jitter along u, and one innovation in 20 is a 10 px outlier.
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  const Eigen::Matrix2d R = 0.16 * Eigen::Matrix2d::Identity();
  const Eigen::Matrix2d S_state = 0.01 * Eigen::Matrix2d::Identity();
  PixelNoiseParams on;
  on.adapt = true;
  PixelNoiseScaleEstimator e(on);
  EXPECT_DOUBLE_EQ(e.scale(), 1.0);
  EXPECT_FALSE(e.update(Eigen::Vector2d(NAN, 0), S_state, R, Eigen::Vector2d(100, 0)));
  double sum = 0.0;
  int n = 0;
  for (int i = 0; i < 4000; ++i) {
    const double angle = 0.001 * i;
    const Eigen::Vector2d u = 300.0 * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    Eigen::Vector2d r =
        0.2 * Eigen::Vector2d(n01(rng), n01(rng)) + 0.1 * Eigen::Vector2d(n01(rng), n01(rng)) - u * 0.02 * n01(rng);
    if (u01(rng) < 0.05) r += Eigen::Vector2d(10.0, -10.0);
    EXPECT_TRUE(e.update(r, S_state, R, u));
    if (i >= 1000) {
      sum += e.scale();
      ++n;
    }
  }
  EXPECT_NEAR(sum / n, 0.25, 0.05);
  // Off: the detector's covariance as it comes.
  PixelNoiseParams off;
  off.adapt = false;
  PixelNoiseScaleEstimator fixed(off);
  for (int i = 0; i < 100; ++i) fixed.update(Eigen::Vector2d(0.01, 0.01), S_state, R, Eigen::Vector2d(100, 0));
  EXPECT_DOUBLE_EQ(fixed.scale(), 1.0);
}

TEST(CameraFusion, PixelNoiseScaleFollowsTheTrueNoise) {
  // The observations carry 0.25 px of noise but claim 0.5 px: each camera's scale must come out
  // near (0.25 / 0.5)^2, and the filter's covariance must stay honest (NEES per dof in [0.5, 2]).
  RobotParams robot;
  robot.noise.slip_variance_m2_per_m = 4e-5;
  const auto run = drive(robot, 40.0, 21);
  std::vector<syn::CameraClock> clocks(4);
  for (int c = 0; c < 4; ++c) clocks[c].phase_s = 0.025 * c;
  auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 4), clocks, 0.25, 22);
  for (auto& ob : cams.observations) ob.cov_px2 *= 4.0;
  FusionParams cfg;
  cfg.robot = robot;
  cfg.pixel_noise.adapt = true;
  EvaluationOptions options;
  options.nees_skip_s = 15.0;
  const FusionEvaluation ev = evaluate_fusion(cfg, inputs_of(run, cams), options);
  for (const auto& c : ev.cameras) EXPECT_NEAR(c.pixel_noise_scale, 0.25, 0.08) << c.name;
  EXPECT_GT(ev.nees_mean / 3.0, 0.5);
  EXPECT_LT(ev.nees_mean / 3.0, 2.0);
  cfg.pixel_noise.adapt = false;
  const FusionEvaluation fixed = evaluate_fusion(cfg, inputs_of(run, cams), options);
  for (const auto& c : fixed.cameras) EXPECT_DOUBLE_EQ(c.pixel_noise_scale, 1.0);
  EXPECT_LT(fixed.nees_mean, ev.nees_mean) << "a covariance 4x too large makes the filter under-confident";
}

// The localizer node and the offline evaluation pick the marker among same-coloured blobs by one
// rule: nearest the prediction, or the largest while there is none.
TEST(CameraFusion, MarkerCandidateNearestThePredictionElseTheLargest) {
  std::vector<MarkerCandidate> candidates(3);
  candidates[0].pixel_px = Eigen::Vector2d(100, 100);
  candidates[0].area_px2 = 50;
  candidates[1].pixel_px = Eigen::Vector2d(400, 300);
  candidates[1].area_px2 = 900;  // a distractor, larger than the marker
  candidates[2].pixel_px = Eigen::Vector2d(120, 90);
  candidates[2].area_px2 = 10;
  EXPECT_EQ(pick_marker_candidate(std::nullopt, candidates), 1);
  EXPECT_EQ(pick_marker_candidate(Eigen::Vector2d(101, 99), candidates), 0);
  EXPECT_EQ(pick_marker_candidate(Eigen::Vector2d(119, 91), candidates), 2);
  EXPECT_EQ(pick_marker_candidate(Eigen::Vector2d(0, 0), {}), -1);
}

TEST(SavedTimeOffset, PriorStdGrowsWithTheClockDriftSinceTheSaveAndIsCapped) {
  const SavedTimeOffset saved{0.04, 0.003, 0.0};
  const double q = TimeOffsetParams{}.random_walk_s_per_sqrt_s;  // 1e-4 s/sqrt(s)
  // Just saved: the std it was saved with.
  EXPECT_NEAR(saved_offset_prior_std_s(saved, 0.0, q, 0.1), 0.003, 1e-12);
  // An hour later: sqrt(3^2 + (0.1 * 60)^2) ms = sqrt(45) ms.
  EXPECT_NEAR(saved_offset_prior_std_s(saved, 3600.0, q, 0.1), std::sqrt(45.0) * 1e-3, 1e-9);
  // A year later it says no more than no file at all.
  EXPECT_DOUBLE_EQ(saved_offset_prior_std_s(saved, 3.2e7, q, 0.1), 0.1);
  // A file from the future, or one without a std: the prior with no saved estimate.
  EXPECT_DOUBLE_EQ(saved_offset_prior_std_s(saved, -5.0, q, 0.1), 0.1);
  EXPECT_DOUBLE_EQ(saved_offset_prior_std_s(SavedTimeOffset{0.04, 0.0, 0.0}, 10.0, q, 0.1), 0.1);
}
