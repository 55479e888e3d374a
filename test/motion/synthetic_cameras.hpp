// Fixed cameras around the synthetic drive (synthetic_run.hpp), each on its own clock: exposures at
// its own phase and rate, a stamp that is its clock (offset) or the receipt time (latency with
// jitter), noisy blob centroids of the marker at the true exposure instant. For the motion tests
// and bench/fusion.cpp; the sim module renders the real thing.
#pragma once

#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "synthetic_run.hpp"

#include <algorithm>
#include <random>
#include <vector>

namespace mcl::motion::synthetic {

struct CameraClock {
  double phase_s = 0.0;
  double period_s = 0.1;
  double stamp_offset_s = 0.0;  // stamp - exposure (mean)
  double stamp_jitter_s = 0.0;  // std of stamp - exposure around the mean (receipt stamps)
  double latency_s = 0.04;      // exposure -> arrival (mean); arrival jitters with the stamp jitter
  double drop_probability = 0.0;
};

struct CameraRun {
  std::vector<CameraSetup> cameras;
  std::vector<CameraObservationRecord> observations;
  std::vector<double> exposure_s;  // per observation: the true exposure instant
};

// Four cameras 4 m up at the corners of the run's bounding box (plus a margin), looking at its centre.
inline std::vector<CameraSetup> cameras_around(const Run& run, const RobotParams& robot, int count = 4) {
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (const auto& p : run.truth) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double margin = 2.0;
  const Eigen::Vector3d centre(0.5 * (x0 + x1), 0.5 * (y0 + y1), robot.marker_offset_m.z());
  const Eigen::Vector3d corners[4] = {{x0 - margin, y0 - margin, 4.0},
                                      {x1 + margin, y0 - margin, 4.0},
                                      {x1 + margin, y1 + margin, 4.0},
                                      {x0 - margin, y1 + margin, 4.0}};
  Eigen::Matrix3d K;
  K << 700.0, 0.0, 640.0, 0.0, 700.0, 360.0, 0.0, 0.0, 1.0;
  camera::Distortion d = camera::Distortion::from_vector({-0.12, 0.05, 0.0005, -0.0003, 0.0});
  std::vector<CameraSetup> cameras;
  for (int c = 0; c < count; ++c) {
    CameraSetup s;
    s.model.name = "cam" + std::to_string(c + 1);
    s.model.camera = camera::PinholeCamera(K, d, 1280, 720);
    s.model.T_map_camera = geometry::look_at(corners[c % 4], centre);
    cameras.push_back(s);
  }
  return cameras;
}

// Observations of the marker by each camera on its clock, pixel noise sigma_px (isotropic).
inline CameraRun observe(const Run& run, const RobotParams& robot, std::vector<CameraSetup> cameras,
                         const std::vector<CameraClock>& clocks, double sigma_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  std::vector<TruthRecord> truth;
  for (size_t i = 0; i < run.t.size(); ++i) truth.push_back({run.t[i], run.truth[i]});
  CameraRun out;
  const double t_end = run.t.back();
  for (size_t c = 0; c < cameras.size(); ++c) {
    const CameraClock& clock = clocks.at(c);
    for (double t = clock.phase_s; t < t_end - 0.3; t += clock.period_s) {
      const Pose2D p = interpolate_truth(truth, t);
      const auto projection = project_marker(cameras[c].model, robot.marker_offset_m, p.x, p.y, p.yaw);
      const double jitter = clock.stamp_jitter_s * n01(rng);
      const bool dropped = u01(rng) < clock.drop_probability;
      if (dropped || !projection || !cameras[c].model.camera.in_image(projection->pixel, 5.0)) continue;
      CameraObservationRecord ob;
      ob.camera = static_cast<int>(c);
      ob.stamp_s = t + clock.stamp_offset_s + jitter;
      ob.arrival_s = t + clock.latency_s + std::max(jitter, -0.5 * clock.latency_s);
      ob.pixel_px = projection->pixel + sigma_px * Eigen::Vector2d(n01(rng), n01(rng));
      ob.cov_px2 = sigma_px * sigma_px * Eigen::Matrix2d::Identity();
      out.observations.push_back(ob);
      out.exposure_s.push_back(t);
    }
  }
  out.cameras = std::move(cameras);
  return out;
}

}  // namespace mcl::motion::synthetic
