// Time per fix of mcl::geometry::triangulate (DLT + RANSAC over camera pairs from 4 cameras + chi-square
// gate + weighted Levenberg-Marquardt + covariance) for 2..8 cameras, against peers measured in the
// same run: the plain linear DLT (no refinement) and, for 2 views, cv::triangulatePoints on
// undistorted normalized points. Also the accuracy of each against the Cramer-Rao bound.
#include "multicam_localization/geometry/triangulation.hpp"
#include "multicam_localization/sim/evaluation.hpp"

#include <nlohmann/json.hpp>

#include <opencv2/calib3d.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

using namespace mcl::geometry;

namespace {

std::vector<CameraView> ring_rig(int n) {
  Eigen::Matrix3d K;
  K << 1255, 0, 639.5, 0, 1255, 359.5, 0, 0, 1;
  const auto D = mcl::camera::Distortion::from_vector({-0.12, 0.05, 0.001, -0.0005, -0.01});
  std::vector<CameraView> views;
  const Eigen::Vector3d centre(0.8, 0.65, 1.65);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.3;
    CameraView v;
    v.camera = mcl::camera::PinholeCamera(K, D, 1280, 720);
    v.T_map_camera = look_at(centre + Eigen::Vector3d(3.8 * std::cos(a), 3.8 * std::sin(a), 0.9), {0.8, 0.65, 0.6});
    views.push_back(v);
  }
  return views;
}

template <class F>
double time_us(int reps, F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) f(i);
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / reps;
}

}  // namespace

int main() {
  const double sigma = 0.5;
  std::mt19937 rng(1);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::printf("%-8s %12s %12s %10s %14s %10s %10s %10s\n", "cameras", "ours_us", "plain_dlt_us", "ours/dlt",
              "cv_triang_us", "ours/crlb", "dlt/crlb", "cv/crlb");
  bool ok = true;
  for (int n = 2; n <= 8; ++n) {
    const auto views = ring_rig(n);
    const int sets = 500;
    std::vector<std::vector<PixelObservation>> obs(sets);
    std::vector<Eigen::Vector3d> truth(sets);
    double crlb = 0;
    for (int s = 0; s < sets; ++s) {
      truth[s] = Eigen::Vector3d(0.8 + u(rng), 0.65 + u(rng), 1.65);
      for (int c = 0; c < n; ++c) {
        PixelObservation o;
        o.camera = c;
        o.pixel = *views[c].camera.project(invert(views[c].T_map_camera) * truth[s]) +
                  sigma * Eigen::Vector2d(n01(rng), n01(rng));
        o.covariance_px2 = Eigen::Matrix2d::Identity() * sigma * sigma;
        obs[s].push_back(o);
      }
      crlb += cramer_rao_bound(views, truth[s], sigma)->trace() / sets;
    }
    const int reps = 4000;
    double sq_ours = 0, sq_dlt = 0, sq_cv = 0;
    volatile double sink = 0;
    const double ours = time_us(reps, [&](int i) {
      const auto r = triangulate(views, obs[i % sets]);
      sink = sink + r.position_map.x();
      if (i < sets) sq_ours += (r.position_map - truth[i]).squaredNorm();
    });
    const double dlt = time_us(reps, [&](int i) {
      const auto r = triangulate_dlt(views, obs[i % sets]);
      sink = sink + r->x();
      if (i < sets) sq_dlt += (*r - truth[i]).squaredNorm();
    });
    double cv_us = std::nan("");
    if (n == 2) {
      cv::Matx34d P[2];
      for (int c = 0; c < 2; ++c) {
        const Transform T = invert(views[c].T_map_camera);
        for (int r = 0; r < 3; ++r) {
          for (int k = 0; k < 3; ++k) P[c](r, k) = T.linear()(r, k);
          P[c](r, 3) = T.translation()(r);
        }
      }
      cv_us = time_us(reps, [&](int i) {
        const auto& o = obs[i % sets];
        // Same input as ours: undistorted normalized points (cv::undistortPoints' job is done by the
        // shared camera model, timed here as part of the peer).
        const auto a = views[0].camera.undistort_pixel(o[0].pixel), b = views[1].camera.undistort_pixel(o[1].pixel);
        cv::Mat X;
        cv::triangulatePoints(P[0], P[1], cv::Mat(cv::Matx21d(a->x(), a->y())), cv::Mat(cv::Matx21d(b->x(), b->y())),
                              X);
        const Eigen::Vector3d p(X.at<double>(0) / X.at<double>(3), X.at<double>(1) / X.at<double>(3),
                                X.at<double>(2) / X.at<double>(3));
        sink = sink + p.x();
        if (i < sets) sq_cv += (p - truth[i]).squaredNorm();
      });
    }
    const double r_ours = std::sqrt(sq_ours / sets / crlb), r_dlt = std::sqrt(sq_dlt / sets / crlb);
    std::printf("%-8d %12.2f %12.2f %10.2f %14s %10.3f %10.3f %10s\n", n, ours, dlt, ours / dlt,
                n == 2 ? std::to_string(cv_us).substr(0, 6).c_str() : "-", r_ours, r_dlt,
                n == 2 ? std::to_string(std::sqrt(sq_cv / sets / crlb)).substr(0, 5).c_str() : "-");
    ok = ok && r_ours < 1.15;
  }
  std::printf(
      "rig: n cameras on a 3.8 m circle, 0.9 m above a marker at 1.65 m, 1280x720 f=1255 px with distortion, "
      "sigma %.1f px; ours = RANSAC (n >= 4) + gate + weighted LM + covariance\n",
      sigma);
  // The whole pipeline on the simulated default lab at JPEG quality 10 (render -> JPEG -> decode ->
  // blob -> triangulation), against the Cramer-Rao bound of the same rig and measured pixel noise.
  const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 1);
  mcl::sim::EvaluationOptions eval;
  eval.frames = 30;
  const auto summary = mcl::sim::summarize_evaluation(lab, mcl::sim::run_evaluation(lab, eval), eval);
  std::printf(
      "sim default lab, JPEG q%d, %d frames: rms %.2f mm, CRLB %.2f mm, ratio %.2f (target <= 1.3), max %.2f mm "
      "(target <= 5 mm); all-cameras DLT %.2f mm, oracle best pair %.2f mm\n",
      summary["jpeg_quality"].get<int>(), eval.frames, 1e3 * summary["rms_m"].get<double>(),
      1e3 * summary["crlb_rms_m"].get<double>(), summary["ratio"].get<double>(), 1e3 * summary["max_m"].get<double>(),
      1e3 * summary["comparison"]["all_cameras_dlt_rms_m"].get<double>(),
      1e3 * summary["comparison"]["oracle_best_pair"]["rms_m"].get<double>());
  return ok ? 0 : 1;
}
