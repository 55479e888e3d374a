#include "multicam_localization/sim/evaluation.hpp"

#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace mcl::sim {
namespace {

std::vector<geometry::CameraView> true_views(const Lab& lab) {
  std::vector<geometry::CameraView> views;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    geometry::CameraView v;
    v.name = lab.camera_name(c);
    v.camera = lab.calibration(c).pinhole();
    v.T_map_camera = lab.T_map_camera(c);
    views.push_back(v);
  }
  return views;
}

double rms(const std::vector<double>& sq) {
  if (sq.empty()) return std::nan("");
  double s = 0;
  for (double v : sq) s += v;
  return std::sqrt(s / sq.size());
}

}  // namespace

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

motion::FusionInputs lab_ticks_and_truth(const Lab& lab, double t0_s, double t1_s, double rate_hz) {
  std::vector<double> times;
  const long n = std::lround((t1_s - t0_s) * rate_hz);
  for (long i = 0; i <= n; ++i) times.push_back(t0_s + static_cast<double>(i) / rate_hz);
  return lab_ticks_and_truth(lab, times);
}

motion::FusionInputs lab_ticks_and_truth(const Lab& lab, const std::vector<double>& times_s) {
  motion::FusionInputs run;
  for (const double t : times_s) {
    const auto w = lab.wheel_ticks(t);
    run.ticks.push_back({t, w.left, w.right});
    const auto p = lab.robot().pose(t);
    run.truth.push_back({t, {p.x_m, p.y_m, p.yaw_rad}});
  }
  return run;
}

motion::RobotParams robot_params_of(const Lab& lab, double slip_variance_m2_per_m) {
  const auto& r = lab.config().robot;
  motion::RobotParams p = r.drive;
  p.noise.slip_variance_m2_per_m = slip_variance_m2_per_m;
  if (const std::string problem = p.validate(); !problem.empty()) throw std::invalid_argument(problem);
  return p;
}

detect::BlobDetectorParams marker_blob_params(const LabParams& config) {
  const Eigen::Vector3d& bgr = config.robot.marker_bgr;
  cv::Mat px(1, 1, CV_8UC3, cv::Scalar(bgr.x(), bgr.y(), bgr.z())), hsv;
  cv::cvtColor(px, hsv, cv::COLOR_BGR2HSV);
  const cv::Vec3b h = hsv.at<cv::Vec3b>(0, 0);
  detect::ColourClass marker;
  marker.label = 0;
  marker.class_name = "marker";
  // Hue is what shading and JPEG keep best; saturation and value get wide margins for the shaded side.
  marker.hue_min = (h[0] + 180 - 12) % 180;
  marker.hue_max = (h[0] + 12) % 180;
  marker.sat_min = std::max(40, h[1] / 2);
  marker.val_min = 30;
  detect::BlobDetectorParams params;
  params.classes = {marker};
  return params;
}

std::vector<FrameResult> run_evaluation(const Lab& lab, const EvaluationOptions& options) {
  if (options.frames <= 0) throw std::invalid_argument("evaluation needs frames > 0");
  const auto views = true_views(lab);
  const int n = lab.num_cameras();
  const detect::BlobDetector detector(marker_blob_params(lab.config()));
  ingest::JpegDecoder decoder;
  detect::TargetSelector selector;
  selector.class_name = "marker";
  const double radius = lab.config().robot.marker_radius_m;
  geometry::TriangulationOptions fixed = options.triangulation;
  fixed.fixed_height_m = lab.config().robot.marker_height_m();  // robot on the flat floor
  geometry::TriangulationOptions pair = options.triangulation;
  pair.subset = geometry::SubsetPolicy::kBestPredictedPair;

  std::vector<FrameResult> results;
  for (int k = 0; k < options.frames; ++k) {
    FrameResult f;
    f.t_s = options.start_s + k * options.frame_period_s;
    f.truth_m = lab.marker_position(f.t_s);
    f.cameras.resize(n);
    std::vector<std::optional<detect::ObservationSet>> sets(n);
    for (int c = 0; c < n; ++c) {
      CameraSample& s = f.cameras[c];
      s.visible = lab.marker_visible(c, f.t_s);
      const Eigen::Vector3d p_camera = geometry::invert(views[c].T_map_camera) * f.truth_m;
      if (const auto uv = views[c].camera.project(p_camera)) s.true_pixel = *uv;
      s.sphere_offset_px = geometry::sphere_centroid_offset_px(views[c].camera, p_camera, radius);
      const cv::Mat image = decoder.decode(lab.render_jpeg(c, f.t_s));
      detect::ObservationSet set = detector.detect(image);
      set.camera_name = views[c].name;
      set.stamp_s = f.t_s;
      // For the per-camera statistics only: the candidate nearest the truth.
      double best = 1e300;
      for (const auto& o : set.observations) {
        if (!selector.matches(o)) continue;
        const double d = (o.pixel - s.true_pixel - s.sphere_offset_px).norm();
        if (d < best) {
          best = d;
          s.detected = true;
          s.pixel = o.pixel;
          s.covariance_px2 = o.covariance_px2;
        }
      }
      sets[c] = set;
    }

    const auto t0 = std::chrono::steady_clock::now();
    const double r = options.sphere_correction ? radius : 0.0;
    f.fix =
        detect::fix_sphere_from_observation_sets(views, sets, selector, options.triangulation, r, &f.fix_uncorrected);
    f.fix_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    for (int c = 0; c < n; ++c)
      if (f.cameras[c].detected && options.sphere_correction && f.fix_uncorrected.ok)
        f.cameras[c].pixel -= geometry::sphere_centroid_offset_px(
            views[c].camera, geometry::invert(views[c].T_map_camera) * f.fix_uncorrected.position_map, radius);
    f.fix_fixed_height = detect::fix_sphere_from_observation_sets(views, sets, selector, fixed, r);
    f.fix_best_pair = detect::fix_sphere_from_observation_sets(views, sets, selector, pair, r);

    // The source report's method: linear DLT on the raw centroids (first blob of the class).
    std::vector<geometry::PixelObservation> raw(n);
    std::vector<bool> has(n, false);
    for (int c = 0; c < n; ++c) {
      for (const auto& o : sets[c]->observations) {
        if (!selector.matches(o)) continue;
        raw[c].camera = c;
        raw[c].pixel = o.pixel;
        has[c] = true;
        break;
      }
    }
    std::vector<geometry::PixelObservation> all;
    for (int c = 0; c < n; ++c)
      if (has[c]) all.push_back(raw[c]);
    if (all.size() >= 2) f.fix_all_dlt = geometry::triangulate_dlt(views, all);
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b)
        f.pair_dlt.push_back(has[a] && has[b] ? geometry::triangulate_dlt(views, {raw[a], raw[b]})
                                              : std::optional<Eigen::Vector3d>());
    results.push_back(std::move(f));
  }
  return results;
}

nlohmann::json summarize_evaluation(const Lab& lab, const std::vector<FrameResult>& frames,
                                    const EvaluationOptions& options) {
  const int n = lab.num_cameras();
  const auto views = true_views(lab);
  // Per camera: the empirical pixel error of the centroids used (mean and covariance about it).
  std::vector<Eigen::Vector2d> mean(n, Eigen::Vector2d::Zero());
  std::vector<Eigen::Matrix2d> cov(n, Eigen::Matrix2d::Zero());
  std::vector<int> count(n, 0), visible(n, 0);
  std::vector<double> raw_offset_sq;
  for (const auto& f : frames)
    for (int c = 0; c < n; ++c) {
      visible[c] += f.cameras[c].visible ? 1 : 0;
      if (!f.cameras[c].detected) continue;
      mean[c] += f.cameras[c].pixel - f.cameras[c].true_pixel;
      ++count[c];
      raw_offset_sq.push_back(f.cameras[c].sphere_offset_px.squaredNorm());
    }
  for (int c = 0; c < n; ++c) {
    if (count[c] > 0) mean[c] /= count[c];
    for (const auto& f : frames)
      if (f.cameras[c].detected) {
        const Eigen::Vector2d e = f.cameras[c].pixel - f.cameras[c].true_pixel - mean[c];
        cov[c] += e * e.transpose();
      }
    if (count[c] > 1) cov[c] /= (count[c] - 1);
  }

  std::vector<double> sq, sq_xy, sq_z, sq_uncorrected, sq_fixed_xy, sq_pair, sq_dlt, crlb_trace, pred_trace, nees;
  std::vector<double> sq_no_bias_crlb;
  double max_err = 0, time_us = 0, used = 0;
  long rejected = 0;
  int fixes = 0;
  std::vector<std::vector<double>> sq_pairs(n * (n - 1) / 2);
  for (const auto& f : frames) {
    if (f.fix.ok) {
      const Eigen::Vector3d e = f.fix.position_map - f.truth_m;
      sq.push_back(e.squaredNorm());
      sq_xy.push_back(e.head<2>().squaredNorm());
      sq_z.push_back(e.z() * e.z());
      max_err = std::max(max_err, e.norm());
      pred_trace.push_back(f.fix.covariance_m2.trace());
      nees.push_back(e.dot(f.fix.covariance_m2.inverse() * e));
      used += f.fix.used_cameras.size();
      rejected += static_cast<long>(f.fix.rejected_cameras.size());
      ++fixes;
      // The bound for this frame: the cameras that detected the marker, with their empirical
      // pixel noise, at the true point.
      std::vector<geometry::PixelObservation> obs;
      for (int c = 0; c < n; ++c)
        if (f.cameras[c].detected) {
          geometry::PixelObservation o;
          o.camera = c;
          o.pixel = f.cameras[c].true_pixel;
          o.covariance_px2 = cov[c];
          obs.push_back(o);
        }
      if (const auto C = geometry::predicted_covariance(views, obs, f.truth_m, options.triangulation))
        crlb_trace.push_back(C->trace());
    }
    time_us += f.fix_time_us;
    if (f.fix_uncorrected.ok) sq_uncorrected.push_back((f.fix_uncorrected.position_map - f.truth_m).squaredNorm());
    if (f.fix_fixed_height.ok)
      sq_fixed_xy.push_back((f.fix_fixed_height.position_map - f.truth_m).head<2>().squaredNorm());
    if (f.fix_best_pair.ok) sq_pair.push_back((f.fix_best_pair.position_map - f.truth_m).squaredNorm());
    if (f.fix_all_dlt) sq_dlt.push_back((*f.fix_all_dlt - f.truth_m).squaredNorm());
    for (size_t p = 0; p < f.pair_dlt.size(); ++p)
      if (f.pair_dlt[p]) sq_pairs[p].push_back((*f.pair_dlt[p] - f.truth_m).squaredNorm());
  }

  // The source report's best pair: the fixed pair with the lowest error, chosen with the ground
  // truth (which a deployed system does not have).
  nlohmann::json pairs = nlohmann::json::array();
  double best_pair_rms = std::nan("");
  nlohmann::json best_pair_names;
  size_t p = 0;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b, ++p) {
      const double r = rms(sq_pairs[p]);
      const nlohmann::json names = {lab.camera_name(a), lab.camera_name(b)};
      pairs.push_back({{"cameras", names}, {"fixes", sq_pairs[p].size()}, {"rms_m", number_or_null(r)}});
      // Only pairs that fix (nearly) every frame the pipeline fixes are candidates.
      if (std::isfinite(r) && sq_pairs[p].size() + frames.size() / 20 >= static_cast<size_t>(fixes) &&
          !(r >= best_pair_rms)) {
        best_pair_rms = r;
        best_pair_names = names;
      }
    }

  nlohmann::json cams = nlohmann::json::array();
  for (int c = 0; c < n; ++c)
    cams.push_back({{"name", lab.camera_name(c)},
                    {"visible_frames", visible[c]},
                    {"detected_frames", count[c]},
                    {"pixel_bias_px", {mean[c].x(), mean[c].y()}},
                    {"pixel_sigma_px", {std::sqrt(cov[c](0, 0)), std::sqrt(cov[c](1, 1))}}});

  const double rms_m = rms(sq);
  const double crlb_rms_m = rms(crlb_trace);
  nlohmann::json out = {
      {"ok", fixes > 0},
      {"frames", frames.size()},
      {"fixes", fixes},
      {"seed", lab.seed()},
      {"jpeg_quality", lab.config().render.jpeg_quality},
      {"rms_m", number_or_null(rms_m)},
      {"crlb_rms_m", number_or_null(crlb_rms_m)},
      {"ratio", number_or_null(rms_m / crlb_rms_m)},
      {"max_m", max_err},
      {"xy_rms_m", number_or_null(rms(sq_xy))},
      {"z_rms_m", number_or_null(rms(sq_z))},
      {"us_per_fix", frames.empty() ? 0.0 : time_us / frames.size()},
      {"predicted_rms_m", number_or_null(rms(pred_trace))},
      {"mean_nees", nees.empty() ? nlohmann::json(nullptr)
                                 : nlohmann::json(std::accumulate(nees.begin(), nees.end(), 0.0) / nees.size())},
      {"mean_cameras_used", fixes ? used / fixes : 0.0},
      {"rejected_observations", rejected},
      {"sphere_correction",
       {{"enabled", options.sphere_correction},
        {"offset_rms_px", number_or_null(rms(raw_offset_sq))},
        {"rms_m_uncorrected", number_or_null(rms(sq_uncorrected))}}},
      {"fixed_height",
       {{"height_m", lab.config().robot.marker_height_m()}, {"xy_rms_m", number_or_null(rms(sq_fixed_xy))}}},
      {"comparison",
       {{"subset_choice_rms_m", number_or_null(rms_m)},
        {"all_cameras_dlt_rms_m", number_or_null(rms(sq_dlt))},
        {"best_predicted_pair_rms_m", number_or_null(rms(sq_pair))},
        {"oracle_best_pair", {{"cameras", best_pair_names}, {"rms_m", number_or_null(best_pair_rms)}}},
        {"pairs_dlt", pairs}}},
      {"cameras", cams}};
  return out;
}

}  // namespace mcl::sim
