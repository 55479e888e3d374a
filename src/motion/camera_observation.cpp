#include "multicam_localization/motion/camera_observation.hpp"

#include "problems.hpp"

#include "multicam_localization/geometry/triangulation.hpp"

#include <yaml-cpp/yaml.h>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mcl::motion {

namespace {

// Blob centroid of the marker centred at p_camera: its projection plus, for a sphere, the ellipse
// centre's offset.
std::optional<Eigen::Vector2d> centroid_of(const CameraModel& camera, const Eigen::Vector3d& p_camera) {
  const auto pixel = camera.camera.project(p_camera);
  if (!pixel) return std::nullopt;
  if (camera.marker_radius_m <= 0.0) return pixel;
  return *pixel + geometry::sphere_centroid_offset_px(camera.camera, p_camera, camera.marker_radius_m);
}

std::optional<Eigen::Vector3d> ray_meets_plane(const CameraModel& camera, const Eigen::Vector2d& pixel,
                                               double height_m) {
  const auto ray_cam = camera.camera.unproject(pixel);
  if (!ray_cam) return std::nullopt;
  const Eigen::Vector3d ray = camera.T_map_camera.linear() * *ray_cam;
  const Eigen::Vector3d origin = camera.T_map_camera.translation();
  if (std::abs(ray.z()) < 1e-9) return std::nullopt;
  const double lambda = (height_m - origin.z()) / ray.z();
  if (!(lambda > 0.0)) return std::nullopt;
  return origin + lambda * ray;
}

}  // namespace

std::optional<MarkerProjection> project_marker(const CameraModel& camera, const Eigen::Vector3d& o, double x, double y,
                                               double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  MarkerProjection out;
  out.marker_map = Eigen::Vector3d(x + c * o.x() - s * o.y(), y + s * o.x() + c * o.y(), o.z());
  const Eigen::Matrix3d R_camera_map = camera.T_map_camera.linear().transpose();
  const Eigen::Vector3d p_camera = R_camera_map * (out.marker_map - camera.T_map_camera.translation());
  if (!(p_camera.z() > 1e-6)) return std::nullopt;
  const auto pixel = centroid_of(camera, p_camera);
  if (!pixel) return std::nullopt;
  out.pixel = *pixel;
  Eigen::Matrix<double, 2, 3> J_cam = camera.camera.project_jacobian(p_camera);
  if (camera.marker_radius_m > 0.0) {
    // The sphere offset varies slowly with the point: central differences are plenty.
    const double h = 1e-4 * std::max(1.0, p_camera.norm());
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      J_cam.col(k) += (geometry::sphere_centroid_offset_px(camera.camera, p_camera + dp, camera.marker_radius_m) -
                       geometry::sphere_centroid_offset_px(camera.camera, p_camera - dp, camera.marker_radius_m)) /
                      (2.0 * h);
    }
  }
  out.J_point = J_cam * R_camera_map;
  Eigen::Matrix3d dp_dpose = Eigen::Matrix3d::Zero();
  dp_dpose(0, 0) = 1.0;
  dp_dpose(1, 1) = 1.0;
  dp_dpose(0, 2) = -s * o.x() - c * o.y();
  dp_dpose(1, 2) = c * o.x() - s * o.y();
  out.J_pose = out.J_point * dp_dpose;
  return out;
}

std::optional<SingleViewFix> marker_from_single_view(const CameraModel& camera, const Eigen::Vector2d& pixel,
                                                     const Eigen::Matrix2d& covariance_px2, double height_m,
                                                     double height_variance_m2) {
  const auto p = ray_meets_plane(camera, pixel, height_m);
  if (!p) return std::nullopt;
  Eigen::Matrix<double, 3, 2> J;
  const double h = 0.5;  // px: the map is smooth over a pixel
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d d = Eigen::Vector2d::Zero();
    d[k] = h;
    const auto a = ray_meets_plane(camera, pixel + d, height_m);
    const auto b = ray_meets_plane(camera, pixel - d, height_m);
    if (!a || !b) return std::nullopt;
    J.col(k) = (*a - *b) / (2.0 * h);
  }
  // A height error moves the point along the ray: d p / d height = ray / ray_z.
  const Eigen::Vector3d along =
      (*p - camera.T_map_camera.translation()) / (height_m - camera.T_map_camera.translation().z());
  SingleViewFix fix;
  fix.p_map = *p;
  fix.cov_m2 = J * covariance_px2 * J.transpose() + height_variance_m2 * along * along.transpose();
  fix.cov_m2 = 0.5 * (fix.cov_m2 + fix.cov_m2.transpose());
  return fix;
}

std::string TimeOffsetParams::validate() const {
  std::vector<std::string> problems;
  if (!std::isfinite(initial_offset_s) || std::abs(initial_offset_s) > 10.0)
    problems.push_back("time offset: initial_offset_s must be finite and within 10 s");
  if (!(initial_std_s > 0.0 && initial_std_s <= 10.0))
    problems.push_back("time offset: initial_std_s must be in (0, 10] s");
  if (!(random_walk_s_per_sqrt_s >= 0.0 && random_walk_s_per_sqrt_s < 1.0))
    problems.push_back("time offset: random_walk_s_per_sqrt_s must be in [0, 1)");
  if (!(min_image_speed_px_per_s >= 0.0)) problems.push_back("time offset: min_image_speed_px_per_s must be >= 0");
  if (!(jitter_forgetting > 0.0 && jitter_forgetting <= 1.0))
    problems.push_back("time offset: jitter_forgetting must be in (0, 1]");
  if (!(max_jitter_s >= 0.0 && max_jitter_s <= 1.0))
    problems.push_back("time offset: max_jitter_s must be in [0, 1] s");
  if (!(initial_jitter_s >= 0.0 && initial_jitter_s <= max_jitter_s))
    problems.push_back("time offset: initial_jitter_s must be in [0, max_jitter_s]");
  return join_problems(problems);
}

StampJitterEstimator::StampJitterEstimator(const TimeOffsetParams& config)
    : config_(config), jitter_variance_s2_(config.initial_jitter_s * config.initial_jitter_s) {
  if (const std::string problem = config_.validate(); !problem.empty()) throw std::invalid_argument(problem);
}

double StampJitterEstimator::jitter_s() const {
  return std::sqrt(std::clamp(jitter_variance_s2_, 0.0, config_.max_jitter_s * config_.max_jitter_s));
}

Eigen::Matrix2d StampJitterEstimator::pixel_covariance(const Eigen::Vector2d& u) const {
  const double j = jitter_s();
  return j * j * u * u.transpose();
}

bool StampJitterEstimator::update(const Eigen::Vector2d& r, const Eigen::Matrix2d& S, const Eigen::Vector2d& u) {
  if (!r.allFinite() || !S.allFinite() || !u.allFinite() || u.norm() < config_.min_image_speed_px_per_s) return false;
  const Eigen::Matrix2d S_inv = S.inverse();
  const double information = u.dot(S_inv * u);  // 1 / variance of the time misfit without jitter
  if (!(information > 0.0) || !std::isfinite(information)) return false;
  // A stamp error moves the image along u only: a residual the state and the pixel noise cannot
  // explain across u is another blob (a distractor the gate then rejects), not jitter. One such blob
  // 200 px off used to set the estimate to its 100 ms cap for ~30 s (the lab appearance's walking
  // jacket kept all four cameras there).
  const Eigen::Vector2d across(-u.y() / u.norm(), u.x() / u.norm());
  const double r_across = across.dot(r);
  if (r_across * r_across > 9.0 * across.dot(S * across)) return false;
  // Nor is a misfit more than 3x the largest jitter the model allows (a blob along u, far off).
  const double misfit_s = -u.dot(S_inv * r) / information;
  if (std::abs(misfit_s) > 3.0 * config_.max_jitter_s) return false;
  const double excess = misfit_s * misfit_s - 1.0 / information;
  jitter_variance_s2_ += config_.jitter_forgetting * (excess - jitter_variance_s2_);
  ++samples_;
  return true;
}

std::string PixelNoiseParams::validate() const {
  std::vector<std::string> problems;
  if (!(min_scale > 0.0 && min_scale <= 1.0)) problems.push_back("pixel noise: min_scale must be in (0, 1]");
  if (!(max_scale >= 1.0 && max_scale <= 1e4)) problems.push_back("pixel noise: max_scale must be in [1, 1e4]");
  if (!(step > 0.0 && step <= 1.0)) problems.push_back("pixel noise: step must be in (0, 1]");
  return join_problems(problems);
}

PixelNoiseScaleEstimator::PixelNoiseScaleEstimator(const PixelNoiseParams& config) : config_(config) {
  if (const std::string problem = config_.validate(); !problem.empty()) throw std::invalid_argument(problem);
}

bool PixelNoiseScaleEstimator::update(const Eigen::Vector2d& r, const Eigen::Matrix2d& S_state,
                                      const Eigen::Matrix2d& R, const Eigen::Vector2d& u) {
  if (!config_.adapt) return false;
  if (!r.allFinite() || !S_state.allFinite() || !R.allFinite() || !u.allFinite()) return false;
  // Across u; along both axes (their sum: chi-square(2), median 1.386) when the marker stands still.
  const double speed = u.norm();
  double r2, variance, median;
  if (speed > 1e-9) {
    const Eigen::Vector2d n(-u.y() / speed, u.x() / speed);
    r2 = n.dot(r) * n.dot(r);
    variance = n.dot(S_state * n) + scale_ * n.dot(R * n);
    median = 0.455;
  } else {
    const Eigen::Matrix2d S = S_state + scale_ * R;
    if (!(S.determinant() > 0.0)) return false;
    r2 = r.dot(S.inverse() * r);
    variance = 1.0;
    median = 1.386;
  }
  if (!(variance > 0.0)) return false;
  // Big steps first (from k = 1 to a camera's k within ~100 samples), then config_.step.
  const double step = std::max(config_.step, 0.3 / std::sqrt(samples_ + 1.0));
  scale_ *= std::exp(r2 / variance > median ? step : -step);
  scale_ = std::clamp(scale_, config_.min_scale, config_.max_scale);
  ++samples_;
  return true;
}

}  // namespace mcl::motion

namespace mcl::motion {

std::string time_offsets_to_yaml(const std::map<std::string, SavedTimeOffset>& offsets) {
  std::ostringstream out;
  out.precision(9);
  out << "# Per-camera time offsets (frame stamp - true exposure, s), estimated online by the localizer.\n"
         "# Read back as start values (~time_offsets_file).\ncameras:\n";
  if (offsets.empty()) out << "  {}\n";
  for (const auto& [name, o] : offsets)
    out << "  " << name << ": {time_offset_s: " << o.time_offset_s << ", std_s: " << o.std_s
        << ", jitter_s: " << o.jitter_s << "}\n";
  return out.str();
}

std::map<std::string, SavedTimeOffset> parse_time_offsets_yaml(const std::string& text) {
  std::map<std::string, SavedTimeOffset> out;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("time offsets YAML: ") + e.what());
  }
  const YAML::Node cameras = root["cameras"];
  if (!cameras || !cameras.IsMap()) throw std::invalid_argument("time offsets YAML: needs a 'cameras' map");
  for (const auto& entry : cameras) {
    const std::string name = entry.first.as<std::string>();
    SavedTimeOffset o;
    auto read = [&](const char* key, double& value, bool required) {
      const YAML::Node n = entry.second[key];
      if (!n) {
        if (required) throw std::invalid_argument("time offsets YAML: camera '" + name + "' has no " + key);
        return;
      }
      try {
        value = n.as<double>();
      } catch (const YAML::Exception&) {
        throw std::invalid_argument("time offsets YAML: camera '" + name + "': " + key + " is not a number");
      }
      if (!std::isfinite(value) || std::abs(value) > 10.0)
        throw std::invalid_argument("time offsets YAML: camera '" + name + "': " + key +
                                    " must be finite and within 10 s");
    };
    read("time_offset_s", o.time_offset_s, true);
    read("std_s", o.std_s, false);
    read("jitter_s", o.jitter_s, false);
    out[name] = o;
  }
  return out;
}

int pick_marker_candidate(const std::optional<Eigen::Vector2d>& predicted_px,
                          const std::vector<MarkerCandidate>& candidates) {
  int best = -1;
  double best_score = 0.0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    const double score = predicted_px ? (candidates[i].pixel_px - *predicted_px).norm() : -candidates[i].area_px2;
    if (best < 0 || score < best_score) {
      best = static_cast<int>(i);
      best_score = score;
    }
  }
  return best;
}

double saved_offset_prior_std_s(const SavedTimeOffset& saved, double age_s, double random_walk_s_per_sqrt_s,
                                double max_std_s) {
  // A file from the future (a clock set back) or without a std says nothing about the drift since.
  if (!(age_s >= 0.0) || !(saved.std_s > 0.0)) return max_std_s;
  const double variance = saved.std_s * saved.std_s + random_walk_s_per_sqrt_s * random_walk_s_per_sqrt_s * age_s;
  return std::min(max_std_s, std::sqrt(variance));
}

TimeOffsetParams warm_started(TimeOffsetParams timing, const SavedTimeOffset& saved, double age_s) {
  timing.initial_offset_s = saved.time_offset_s;
  timing.initial_std_s = saved_offset_prior_std_s(saved, age_s, timing.random_walk_s_per_sqrt_s, timing.initial_std_s);
  timing.initial_jitter_s = std::clamp(saved.jitter_s, 0.0, timing.max_jitter_s);
  return timing;
}

}  // namespace mcl::motion
