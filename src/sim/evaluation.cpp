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

namespace {

// What every frame of an evaluation shares (the true views, the detector, the fix variants), and
// the steps of one frame: render and detect per camera, the fixes, the plain DLT comparisons.
class FrameEvaluator {
 public:
  FrameEvaluator(const Lab& lab, const EvaluationOptions& options)
      : lab_(lab),
        options_(options),
        views_(true_views(lab)),
        n_(lab.num_cameras()),
        detector_(marker_blob_params(lab.config())),
        radius_(lab.config().robot.marker_radius_m()) {
    selector_.class_name = "marker";
    fixed_ = options.triangulation;
    fixed_.fixed_height_m = lab.config().robot.marker_height_m();  // robot on the flat floor
    pair_ = options.triangulation;
    pair_.subset = geometry::SubsetPolicy::kBestPredictedPair;
  }

  FrameResult evaluate(double t_s) {
    FrameResult f;
    f.t_s = t_s;
    f.truth_m = lab_.marker_position(f.t_s);
    f.cameras.resize(n_);
    std::vector<std::optional<detect::ObservationSet>> sets(n_);
    for (int c = 0; c < n_; ++c) sets[c] = sample_camera(c, f.t_s, f.truth_m, f.cameras[c]);
    add_fixes(sets, f);
    add_dlt_fixes(sets, f);
    return f;
  }

 private:
  // Camera c's truth at t_s and its detections in the rendered frame (into s: the candidate nearest
  // the truth).
  detect::ObservationSet sample_camera(int c, double t_s, const Eigen::Vector3d& truth_m, CameraSample& s) {
    s.visible = lab_.marker_visible(c, t_s);
    const Eigen::Vector3d p_camera = geometry::invert(views_[c].T_map_camera) * truth_m;
    if (const auto uv = views_[c].camera.project(p_camera)) s.true_pixel = *uv;
    s.sphere_offset_px = geometry::sphere_centroid_offset_px(views_[c].camera, p_camera, radius_);
    const cv::Mat image = decoder_.decode(lab_.render_jpeg(c, t_s));
    detect::ObservationSet set = detector_.detect(image);
    set.camera_name = views_[c].name;
    set.stamp_s = t_s;
    // For the per-camera statistics only: the candidate nearest the truth.
    double best = 1e300;
    for (const auto& o : set.observations) {
      if (!selector_.matches(o)) continue;
      const double d = (o.pixel - s.true_pixel - s.sphere_offset_px).norm();
      if (d < best) {
        best = d;
        s.detected = true;
        s.pixel = o.pixel;
        s.covariance_px2 = o.covariance_px2;
      }
    }
    return set;
  }

  // The pipeline's fix (timed) and its variants; the per-camera pixels get the sphere correction.
  void add_fixes(const std::vector<std::optional<detect::ObservationSet>>& sets, FrameResult& f) const {
    const auto t0 = std::chrono::steady_clock::now();
    const double r = options_.sphere_correction ? radius_ : 0.0;
    f.fix = detect::fix_sphere_from_observation_sets(views_, sets, selector_, options_.triangulation, r,
                                                     &f.fix_uncorrected);
    f.fix_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    for (int c = 0; c < n_; ++c)
      if (f.cameras[c].detected && options_.sphere_correction && f.fix_uncorrected.ok)
        f.cameras[c].pixel -= geometry::sphere_centroid_offset_px(
            views_[c].camera, geometry::invert(views_[c].T_map_camera) * f.fix_uncorrected.position_map, radius_);
    f.fix_fixed_height = detect::fix_sphere_from_observation_sets(views_, sets, selector_, fixed_, r);
    f.fix_best_pair = detect::fix_sphere_from_observation_sets(views_, sets, selector_, pair_, r);
  }

  // The source report's method: linear DLT on the raw centroids (first blob of the class), over
  // every detection and over every camera pair.
  void add_dlt_fixes(const std::vector<std::optional<detect::ObservationSet>>& sets, FrameResult& f) const {
    std::vector<geometry::PixelObservation> raw(n_);
    std::vector<bool> has(n_, false);
    for (int c = 0; c < n_; ++c) {
      for (const auto& o : sets[c]->observations) {
        if (!selector_.matches(o)) continue;
        raw[c].camera = c;
        raw[c].pixel = o.pixel;
        has[c] = true;
        break;
      }
    }
    std::vector<geometry::PixelObservation> all;
    for (int c = 0; c < n_; ++c)
      if (has[c]) all.push_back(raw[c]);
    if (all.size() >= 2) f.fix_all_dlt = geometry::triangulate_dlt(views_, all);
    for (int a = 0; a < n_; ++a)
      for (int b = a + 1; b < n_; ++b)
        f.pair_dlt.push_back(has[a] && has[b] ? geometry::triangulate_dlt(views_, {raw[a], raw[b]})
                                              : std::optional<Eigen::Vector3d>());
  }

  const Lab& lab_;
  const EvaluationOptions& options_;
  const std::vector<geometry::CameraView> views_;
  const int n_;
  const detect::BlobDetector detector_;
  ingest::JpegDecoder decoder_;
  detect::TargetSelector selector_;
  const double radius_;                   // the marker's, m
  geometry::TriangulationOptions fixed_;  // the pipeline at the known marker height
  geometry::TriangulationOptions pair_;   // the pipeline on the best predicted pair only
};

}  // namespace

std::vector<FrameResult> run_evaluation(const Lab& lab, const EvaluationOptions& options) {
  if (options.frames <= 0) throw std::invalid_argument("evaluation needs frames > 0");
  FrameEvaluator evaluator(lab, options);
  std::vector<FrameResult> results;
  for (int k = 0; k < options.frames; ++k)
    results.push_back(evaluator.evaluate(options.start_s + k * options.frame_period_s));
  return results;
}

namespace {

// Per camera: the empirical pixel error of the centroids used (mean and covariance about it).
struct CameraPixelErrors {
  std::vector<Eigen::Vector2d> mean;
  std::vector<Eigen::Matrix2d> cov;
  std::vector<int> detected, visible;
  std::vector<double> sphere_offset_sq_px2;  // the uncorrected centroid offsets, every detection
};

CameraPixelErrors camera_pixel_errors(const std::vector<FrameResult>& frames, int n) {
  CameraPixelErrors e{std::vector<Eigen::Vector2d>(n, Eigen::Vector2d::Zero()),
                      std::vector<Eigen::Matrix2d>(n, Eigen::Matrix2d::Zero()),
                      std::vector<int>(n, 0),
                      std::vector<int>(n, 0),
                      {}};
  for (const auto& f : frames)
    for (int c = 0; c < n; ++c) {
      e.visible[c] += f.cameras[c].visible ? 1 : 0;
      if (!f.cameras[c].detected) continue;
      e.mean[c] += f.cameras[c].pixel - f.cameras[c].true_pixel;
      ++e.detected[c];
      e.sphere_offset_sq_px2.push_back(f.cameras[c].sphere_offset_px.squaredNorm());
    }
  for (int c = 0; c < n; ++c) {
    if (e.detected[c] > 0) e.mean[c] /= e.detected[c];
    for (const auto& f : frames)
      if (f.cameras[c].detected) {
        const Eigen::Vector2d d = f.cameras[c].pixel - f.cameras[c].true_pixel - e.mean[c];
        e.cov[c] += d * d.transpose();
      }
    if (e.detected[c] > 1) e.cov[c] /= (e.detected[c] - 1);
  }
  return e;
}

// Squared errors of every variant of the fix against the truth, over the frames.
struct FixErrors {
  std::vector<double> sq, sq_xy, sq_z, sq_uncorrected, sq_fixed_xy, sq_pair, sq_dlt, crlb_trace, pred_trace, nees;
  std::vector<std::vector<double>> sq_pairs;  // per fixed pair (a, b), a < b, in that order
  double max_err = 0, time_us = 0, used = 0;
  long rejected = 0;
  int fixes = 0;
};

FixErrors fix_errors(const Lab& lab, const std::vector<FrameResult>& frames, const CameraPixelErrors& pixel,
                     const EvaluationOptions& options) {
  const int n = lab.num_cameras();
  const auto views = true_views(lab);
  FixErrors e;
  e.sq_pairs.resize(n * (n - 1) / 2);
  for (const auto& f : frames) {
    if (f.fix.ok) {
      const Eigen::Vector3d d = f.fix.position_map - f.truth_m;
      e.sq.push_back(d.squaredNorm());
      e.sq_xy.push_back(d.head<2>().squaredNorm());
      e.sq_z.push_back(d.z() * d.z());
      e.max_err = std::max(e.max_err, d.norm());
      e.pred_trace.push_back(f.fix.covariance_m2.trace());
      e.nees.push_back(d.dot(f.fix.covariance_m2.inverse() * d));
      e.used += f.fix.used_cameras.size();
      e.rejected += static_cast<long>(f.fix.rejected_cameras.size());
      ++e.fixes;
      // The bound for this frame: the cameras that detected the marker, with their empirical
      // pixel noise, at the true point.
      std::vector<geometry::PixelObservation> obs;
      for (int c = 0; c < n; ++c)
        if (f.cameras[c].detected) {
          geometry::PixelObservation o;
          o.camera = c;
          o.pixel = f.cameras[c].true_pixel;
          o.covariance_px2 = pixel.cov[c];
          obs.push_back(o);
        }
      if (const auto C = geometry::predicted_covariance(views, obs, f.truth_m, options.triangulation))
        e.crlb_trace.push_back(C->trace());
    }
    e.time_us += f.fix_time_us;
    if (f.fix_uncorrected.ok) e.sq_uncorrected.push_back((f.fix_uncorrected.position_map - f.truth_m).squaredNorm());
    if (f.fix_fixed_height.ok)
      e.sq_fixed_xy.push_back((f.fix_fixed_height.position_map - f.truth_m).head<2>().squaredNorm());
    if (f.fix_best_pair.ok) e.sq_pair.push_back((f.fix_best_pair.position_map - f.truth_m).squaredNorm());
    if (f.fix_all_dlt) e.sq_dlt.push_back((*f.fix_all_dlt - f.truth_m).squaredNorm());
    for (size_t p = 0; p < f.pair_dlt.size(); ++p)
      if (f.pair_dlt[p]) e.sq_pairs[p].push_back((*f.pair_dlt[p] - f.truth_m).squaredNorm());
  }
  return e;
}

// Every fixed pair's DLT error, and the source report's best pair: the fixed pair with the lowest
// error, chosen with the ground truth (which a deployed system does not have).
nlohmann::json pair_comparison(const Lab& lab, const FixErrors& e, size_t frames, nlohmann::json* oracle_best_pair) {
  const int n = lab.num_cameras();
  nlohmann::json pairs = nlohmann::json::array();
  double best_pair_rms = std::nan("");
  nlohmann::json best_pair_names;
  size_t p = 0;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b, ++p) {
      const double r = rms(e.sq_pairs[p]);
      const nlohmann::json names = {lab.camera_name(a), lab.camera_name(b)};
      pairs.push_back({{"cameras", names}, {"fixes", e.sq_pairs[p].size()}, {"rms_m", number_or_null(r)}});
      // Only pairs that fix (nearly) every frame the pipeline fixes are candidates.
      if (std::isfinite(r) && e.sq_pairs[p].size() + frames / 20 >= static_cast<size_t>(e.fixes) &&
          !(r >= best_pair_rms)) {
        best_pair_rms = r;
        best_pair_names = names;
      }
    }
  *oracle_best_pair = {{"cameras", best_pair_names}, {"rms_m", number_or_null(best_pair_rms)}};
  return pairs;
}

}  // namespace

nlohmann::json summarize_evaluation(const Lab& lab, const std::vector<FrameResult>& frames,
                                    const EvaluationOptions& options) {
  const int n = lab.num_cameras();
  const CameraPixelErrors pixel = camera_pixel_errors(frames, n);
  const FixErrors e = fix_errors(lab, frames, pixel, options);
  nlohmann::json oracle_best_pair;
  const nlohmann::json pairs = pair_comparison(lab, e, frames.size(), &oracle_best_pair);

  nlohmann::json cams = nlohmann::json::array();
  for (int c = 0; c < n; ++c)
    cams.push_back({{"name", lab.camera_name(c)},
                    {"visible_frames", pixel.visible[c]},
                    {"detected_frames", pixel.detected[c]},
                    {"pixel_bias_px", {pixel.mean[c].x(), pixel.mean[c].y()}},
                    {"pixel_sigma_px", {std::sqrt(pixel.cov[c](0, 0)), std::sqrt(pixel.cov[c](1, 1))}}});

  const double rms_m = rms(e.sq);
  const double crlb_rms_m = rms(e.crlb_trace);
  nlohmann::json out = {
      {"ok", e.fixes > 0},
      {"frames", frames.size()},
      {"fixes", e.fixes},
      {"seed", lab.seed()},
      {"jpeg_quality", lab.config().render.jpeg_quality},
      {"rms_m", number_or_null(rms_m)},
      {"crlb_rms_m", number_or_null(crlb_rms_m)},
      {"ratio", number_or_null(rms_m / crlb_rms_m)},
      {"max_m", e.max_err},
      {"xy_rms_m", number_or_null(rms(e.sq_xy))},
      {"z_rms_m", number_or_null(rms(e.sq_z))},
      {"us_per_fix", frames.empty() ? 0.0 : e.time_us / frames.size()},
      {"predicted_rms_m", number_or_null(rms(e.pred_trace))},
      {"mean_nees", e.nees.empty()
                        ? nlohmann::json(nullptr)
                        : nlohmann::json(std::accumulate(e.nees.begin(), e.nees.end(), 0.0) / e.nees.size())},
      {"mean_cameras_used", e.fixes ? e.used / e.fixes : 0.0},
      {"rejected_observations", e.rejected},
      {"sphere_correction",
       {{"enabled", options.sphere_correction},
        {"offset_rms_px", number_or_null(rms(pixel.sphere_offset_sq_px2))},
        {"rms_m_uncorrected", number_or_null(rms(e.sq_uncorrected))}}},
      {"fixed_height",
       {{"height_m", lab.config().robot.marker_height_m()}, {"xy_rms_m", number_or_null(rms(e.sq_fixed_xy))}}},
      {"comparison",
       {{"subset_choice_rms_m", number_or_null(rms_m)},
        {"all_cameras_dlt_rms_m", number_or_null(rms(e.sq_dlt))},
        {"best_predicted_pair_rms_m", number_or_null(rms(e.sq_pair))},
        {"oracle_best_pair", oracle_best_pair},
        {"pairs_dlt", pairs}}},
      {"cameras", cams}};
  return out;
}

}  // namespace mcl::sim
