// bench_fusion: accuracy and cost of the fusion EKF on a 60 s synthetic drive of the lab robot
// (config/robot.yaml, 50 Hz wheel ticks, 10 Hz marker fixes, sigma 3 cm, 0.15 s latency).
//   accuracy: fused RMS vs vision-only RMS (the raw fixes) vs odometry-only RMS (dead reckoning
//             from the true start), NEES; target fused <= 0.7 x vision-only.
//   cost:     us per predict (odometry sample) / update (fix) / late fix, each against a peer
//             measured in the same run: a plain fixed-size Eigen EKF step without history (predict),
//             a textbook dynamic-size Eigen Kalman update (update), and re-running the whole run
//             from the start (the late fix without a history); a camera observation (projection
//             update with time offsets, 4 free-running cameras at 10 Hz, 40 ms late) against the
//             late position fix of the former triangulate-then-fuse path, same drive.
#include "../test/motion/synthetic_cameras.hpp"
#include "../test/motion/synthetic_run.hpp"
#include "multicam_localization/motion/diff_drive_odometry.hpp"
#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/motion/fusion_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

using namespace mcl::motion;
namespace syn = mcl::motion::synthetic;
using Clock = std::chrono::steady_clock;

namespace {

double us_since(Clock::time_point t0, double n) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / n;
}

std::vector<Pose2D> odometry_poses(const RobotParams& robot, const syn::Run& run) {
  DiffDriveOdometry odom(robot);
  std::vector<Pose2D> out;
  for (const auto& tk : run.ticks) {
    odom.update(tk.t, tk.left, tk.right);
    out.push_back(odom.pose());
  }
  return out;
}

FusionEvaluation evaluate(const FusionParams& cfg, const syn::Run& run) {
  const auto rec = syn::to_records(run);
  return evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth);
}

}  // namespace

int main() {
  const RobotParams robot = read_robot_params_file(std::string(MCL_SOURCE_DIR) + "/config/robot.yaml");
  FusionParams cfg;
  cfg.robot = robot;
  std::printf(
      "bench_fusion: 60 s synthetic drive, config/robot.yaml (slip %.1e m^2/m), ticks 50 Hz,\n"
      "fixes 10 Hz sigma 3 cm delivered 0.15 s late\n\n",
      robot.noise.slip_variance_m2_per_m);

  // ---------------------------------------------------------------- accuracy (several seeds)
  std::printf("%-6s %12s %13s %15s %8s %12s %s\n", "seed", "fused_rms_m", "vision_rms_m", "odometry_rms_m", "nees",
              "fused_max_m", "fused/vision");
  double sum_ratio = 0;
  const int seeds = 5;
  for (int s = 1; s <= seeds; ++s) {
    syn::RunParams rc;
    rc.seed = s;
    const auto a = evaluate(cfg, syn::simulate(robot, rc));
    std::printf("%-6d %12.4f %13.4f %15.4f %8.2f %12.4f %.2f\n", s, a.fused_rms_m, a.vision_rms_m, a.odometry_rms_m,
                a.nees_mean, a.fused_max_m, a.fused_rms_m / a.vision_rms_m);
    sum_ratio += a.fused_rms_m / a.vision_rms_m;
  }
  std::printf("mean fused/vision RMS ratio %.2f (target <= 0.70), NEES expected 3 (x, y, yaw)\n\n", sum_ratio / seeds);
  // Same with a slippery floor (16x the slip variance): odometry alone drifts, the fused error stays bounded.
  {
    RobotParams slippery = robot;
    slippery.noise.slip_variance_m2_per_m *= 16.0;
    FusionParams c2 = cfg;
    c2.robot = slippery;
    syn::RunParams rc;
    rc.duration_s = 120.0;
    const auto a = evaluate(c2, syn::simulate(slippery, rc));
    std::printf(
        "slippery floor (16x slip), 120 s: fused %.4f m (max %.4f), vision %.4f m, odometry-only %.4f m "
        "(final %.3f m), NEES %.2f\n\n",
        a.fused_rms_m, a.fused_max_m, a.vision_rms_m, a.odometry_rms_m, a.odometry_final_m, a.nees_mean);
  }

  // ---------------------------------------------------------------- cost
  syn::RunParams rc;
  const auto run = syn::simulate(robot, rc);
  const auto odom = odometry_poses(robot, run);
  const int reps = 20;

  // Predict: FusionFilter::add_odometry (history kept) vs a bare fixed-size EKF predict.
  FusionFilter fp(cfg);
  fp.set_pose(0.0, run.truth[0], Eigen::Matrix3d::Identity() * 1e-4);
  auto t0 = Clock::now();
  for (int r = 0; r < reps; ++r)
    for (size_t i = 0; i < run.ticks.size(); ++i) fp.add_odometry(r * 100.0 + run.ticks[i].t, odom[i]);
  const double ours_predict = us_since(t0, reps * run.ticks.size());
  Vector5d x = Vector5d::Zero();
  Matrix5d P = Matrix5d::Identity() * 1e-3;
  t0 = Clock::now();
  for (int r = 0; r < reps; ++r)
    for (size_t i = 1; i < run.ticks.size(); ++i) {
      const Pose2D d = relative(odom[i - 1], odom[i]);
      const double c = std::cos(x[2]), s = std::sin(x[2]);
      Matrix5d F = Matrix5d::Identity();
      F(0, 2) = -s * d.x - c * d.y;
      F(1, 2) = c * d.x - s * d.y;
      Matrix5d Q = Matrix5d::Identity() * 1e-8;
      P = F * P * F.transpose() + Q;
      x[0] += c * d.x - s * d.y;
      x[1] += s * d.x + c * d.y;
      x[2] += d.yaw;
    }
  const double peer_predict = us_since(t0, reps * (run.ticks.size() - 1));

  // Update: in-order fix (predict to the fix + gated Joseph update + history) vs a textbook
  // dynamic-size Eigen Kalman update (K = P H^T (H P H^T + R)^-1, P = (I - K H) P).
  FusionFilter fu(cfg);
  fu.set_pose(0.0, run.truth[0], Eigen::Matrix3d::Identity() * 1e-4);
  int nfix = 0;
  t0 = Clock::now();
  for (int r = 0; r < reps; ++r)
    for (const auto& fx : run.fixes) {
      fu.add_position_fix(r * 100.0 + fx.t, fx.p, fx.cov);
      ++nfix;
    }
  const double ours_update = us_since(t0, nfix);
  Eigen::MatrixXd Pd = Eigen::MatrixXd::Identity(5, 5) * 1e-3, Hd = Eigen::MatrixXd::Zero(3, 5);
  Eigen::VectorXd xd = Eigen::VectorXd::Zero(5);
  Hd(0, 0) = Hd(1, 1) = 1.0;
  t0 = Clock::now();
  for (int r = 0; r < reps; ++r)
    for (const auto& fx : run.fixes) {
      const Eigen::MatrixXd S = Hd * Pd * Hd.transpose() + Eigen::MatrixXd(fx.cov);
      const Eigen::MatrixXd K = Pd * Hd.transpose() * S.inverse();
      xd += K * (Eigen::VectorXd(fx.p) - Hd * xd);
      Pd = (Eigen::MatrixXd::Identity(5, 5) - K * Hd) * Pd;
      Pd(0, 0) += 1e-6;
    }
  const double peer_update = us_since(t0, reps * run.fixes.size());

  // Late fix (0.15 s late: re-applies ~8 odometry samples and fixes) vs recomputing the run so far.
  double ours_late = 0, peer_late = 0;
  int nlate = 0, nrecompute = 0;
  {
    FusionFilter fl(cfg);
    auto t_ours = Clock::duration::zero(), t_peer = Clock::duration::zero();
    fl.set_pose(0.0, run.truth[0], Eigen::Matrix3d::Identity() * 1e-4);
    size_t next_fix = 0;
    for (size_t i = 0; i < run.ticks.size(); ++i) {
      while (next_fix < run.fixes.size() && run.fixes[next_fix].arrival_t <= run.ticks[i].t) {
        const auto& fx = run.fixes[next_fix++];
        const auto a = Clock::now();
        fl.add_position_fix(fx.t, fx.p, fx.cov);
        t_ours += Clock::now() - a;
        ++nlate;
        if (next_fix % 50 == 0) {  // the peer is O(run length): sample it
          const auto b = Clock::now();
          syn::Run prefix = run;  // the run up to now, recomputed from its start
          prefix.ticks.resize(i + 1);
          evaluate(cfg, prefix);
          t_peer += Clock::now() - b;
          ++nrecompute;
        }
      }
      fl.add_odometry(run.ticks[i].t, odom[i]);
    }
    ours_late = std::chrono::duration<double, std::micro>(t_ours).count() / nlate;
    peer_late = std::chrono::duration<double, std::micro>(t_peer).count() / nrecompute;
  }
  // Camera observation: 4 cameras on their own clocks (phases 0/25/50/75 ms, offsets, 40 ms late),
  // each frame a projection update with the history replayed; the peer is the late fix above.
  double ours_camera = 0;
  int ncamera = 0;
  {
    std::vector<syn::CameraClock> clocks;
    for (int c = 0; c < 4; ++c) clocks.push_back({0.025 * c, 0.1, 0.01 * c, 0.0, 0.04});
    const auto cams = syn::observe(run, robot, syn::cameras_around(run, robot, 4), clocks, 0.5, 1);
    std::vector<size_t> order(cams.observations.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return cams.observations[a].arrival_s < cams.observations[b].arrival_s; });
    FusionFilter fc(cfg);
    for (const auto& c : cams.cameras) fc.add_camera(c.model, c.timing);
    fc.set_pose(0.0, run.truth[0], Eigen::Matrix3d::Identity() * 1e-4);
    auto t_ours = Clock::duration::zero();
    size_t next = 0;
    for (size_t i = 0; i < run.ticks.size(); ++i) {
      while (next < order.size() && cams.observations[order[next]].arrival_s <= run.ticks[i].t) {
        const auto& ob = cams.observations[order[next++]];
        const auto a = Clock::now();
        fc.add_camera_observation(ob.camera, ob.stamp_s, ob.pixel_px, ob.cov_px2);
        t_ours += Clock::now() - a;
        ++ncamera;
      }
      fc.add_odometry(run.ticks[i].t, odom[i]);
    }
    ours_camera = std::chrono::duration<double, std::micro>(t_ours).count() / ncamera;
  }
  std::printf("%-44s %10s %10s %8s\n", "operation", "ours_us", "peer_us", "ratio");
  std::printf("%-44s %10.3f %10.3f %8.2f   (peer: bare fixed-size Eigen EKF predict)\n",
              "predict (odometry sample, history kept)", ours_predict, peer_predict, ours_predict / peer_predict);
  std::printf("%-44s %10.3f %10.3f %8.2f   (peer: textbook MatrixXd Kalman update)\n",
              "update (in-order fix, gated, Joseph)", ours_update, peer_update, ours_update / peer_update);
  std::printf("%-44s %10.3f %10.3f %8.4f   (peer: recompute the run so far, mean over the run)\n",
              "late fix (0.15 s, re-applied history)", ours_late, peer_late, ours_late / peer_late);
  std::printf("%-44s %10.3f %10.3f %8.2f   (peer: the late position fix above, one per 4-camera group)\n",
              "camera observation (projection, 40 ms late)", ours_camera, ours_late, ours_camera / ours_late);
  std::printf(
      "localizer CPU per second of 4 cameras at 10 Hz: %.1f us (camera path) vs %.1f us (one fix per group at 10 Hz)\n",
      40.0 * ours_camera, 10.0 * ours_late);
  return 0;
}
