// A synthetic drive of the lab robot for the motion tests and bench/fusion.cpp: ground truth from
// commanded wheel travels with random slip (the WheelNoise model: var = k |d| per wheel), the raw
// int32 counters the encoders report (right inverted, quantized, starting near the wrap), and
// noisy marker fixes with their covariance, stamped at capture and delivered `latency_s` later.
// Header-only so the tests and the benchmark share it; the sim module renders the real thing.
#pragma once

#include "multicam_localization/motion/diff_drive_odometry.hpp"
#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/motion/robot_params.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace mcl::motion::synthetic {

struct TickSample {
  double t;
  int32_t left, right;
};
struct Fix {
  double t;           // capture stamp
  double arrival_t;   // when the localizer receives it
  Eigen::Vector3d p;  // marker position in map
  Eigen::Matrix3d cov;
  bool outlier = false;
};
struct Run {
  std::vector<double> t;      // odometry sample times
  std::vector<Pose2D> truth;  // map -> base_link at t
  std::vector<TickSample> ticks;
  std::vector<Fix> fixes;
};

struct RunParams {
  double duration_s = 60.0;
  double tick_rate_hz = 50.0;
  double fix_rate_hz = 10.0;
  double latency_s = 0.15;
  double fix_sigma_xy_m = 0.03;
  double fix_sigma_z_m = 0.05;
  double outlier_fraction = 0.0;  // fixes replaced by a wrong point 1-3 m away
  Pose2D start{1.0, 1.0, 0.3};
  unsigned seed = 1;
  // Systematic wheel error: the ground travel is (1 + s) x the wheel rotation (left, right).
  Eigen::Vector2d wheel_scale_errors = Eigen::Vector2d::Zero();
  // Fixes whose capture time falls in [gap_from_s, gap_until_s) are not made (odometry alone).
  double gap_from_s = -1.0, gap_until_s = -1.0;
};

inline Run simulate(const RobotParams& robot, const RunParams& cfg) {
  std::mt19937 rng(cfg.seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  Run run;
  const double dt = 1.0 / cfg.tick_rate_hz;
  const int steps = static_cast<int>(std::lround(cfg.duration_s * cfg.tick_rate_hz));
  const int fix_every = std::max(1, static_cast<int>(std::lround(cfg.tick_rate_hz / cfg.fix_rate_hz)));
  const double m = robot.metres_per_tick(), L = robot.axle_length_m;
  const double k = robot.noise.slip_variance_m2_per_m;
  // Encoders start near +-2^31 so every run crosses the counter wrap.
  double left_cum_ticks = 2147483647.0 - 20000.0, right_cum_ticks = -2147483648.0 + 20000.0;
  auto raw = [](double cum) {
    const int64_t ticks = static_cast<int64_t>(std::floor(cum));
    return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(ticks)));
  };
  Pose2D pose = cfg.start;
  for (int i = 0; i <= steps; ++i) {
    const double t = i * dt;
    run.t.push_back(t);
    run.truth.push_back(pose);
    run.ticks.push_back({t, raw(left_cum_ticks), raw(right_cum_ticks)});
    if (i % fix_every == 0 && !(t >= cfg.gap_from_s && t < cfg.gap_until_s)) {
      const Eigen::Vector3d& o = robot.marker_offset_m;
      const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
      const Eigen::Vector3d truth(pose.x + c * o.x() - s * o.y(), pose.y + s * o.x() + c * o.y(), o.z());
      // A covariance that varies like a triangulator's (anisotropic, rotating with the geometry).
      const double a = 0.6 + 0.8 * u01(rng), b = 0.6 + 0.8 * u01(rng), phi = M_PI * u01(rng);
      Eigen::Matrix2d Rot;
      Rot << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      cov.topLeftCorner<2, 2>() = Rot * Eigen::Vector2d(a * a, b * b).asDiagonal() * Rot.transpose() *
                                  (cfg.fix_sigma_xy_m * cfg.fix_sigma_xy_m);
      cov(2, 2) = cfg.fix_sigma_z_m * cfg.fix_sigma_z_m;
      const Eigen::Matrix3d Lc = cov.llt().matrixL();
      Fix f{t, t + cfg.latency_s, truth + Lc * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)), cov};
      if (u01(rng) < cfg.outlier_fraction) {
        const double ang = 2 * M_PI * u01(rng), dist = 1.0 + 2.0 * u01(rng);
        f.p += Eigen::Vector3d(dist * std::cos(ang), dist * std::sin(ang), 0.0);
        f.outlier = true;
      }
      run.fixes.push_back(f);
    }
    if (i == steps) break;
    // Command: cruise with a slowly varying turn rate, stop-and-spin now and then.
    const double phase = std::fmod(t, 20.0);
    double v = 0.25 + 0.1 * std::sin(0.3 * t), w = 0.5 * std::sin(0.21 * t) + 0.2 * std::sin(0.05 * t);
    if (phase > 17.0) {
      v = 0.0;
      w = 0.8;
    }
    const double dl_cmd = (v - 0.5 * L * w) * dt, dr_cmd = (v + 0.5 * L * w) * dt;
    left_cum_ticks += dl_cmd / m * (robot.invert_left ? -1.0 : 1.0);
    right_cum_ticks += dr_cmd / m * (robot.invert_right ? -1.0 : 1.0);
    // The ground travel differs from the wheel rotation by the slip.
    const double dl = dl_cmd * (1.0 + cfg.wheel_scale_errors.x()) + n01(rng) * std::sqrt(k * std::abs(dl_cmd));
    const double dr = dr_cmd * (1.0 + cfg.wheel_scale_errors.y()) + n01(rng) * std::sqrt(k * std::abs(dr_cmd));
    pose = integrate_arc(pose, 0.5 * (dl + dr), (dr - dl) / L);
  }
  return run;
}

struct Records {
  std::vector<TickRecord> ticks;
  std::vector<FixRecord> fixes;
  std::vector<TruthRecord> truth;
};

inline Records to_records(const Run& run) {
  Records r;
  for (const auto& t : run.ticks) r.ticks.push_back({t.t, t.left, t.right});
  for (const auto& f : run.fixes) r.fixes.push_back({f.t, f.arrival_t, f.p, f.cov});
  for (size_t i = 0; i < run.t.size(); ++i) r.truth.push_back({run.t[i], run.truth[i]});
  return r;
}

}  // namespace mcl::motion::synthetic
