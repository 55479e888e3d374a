// One camera's view of the robot's marker as a measurement of the planar base pose: the marker
// point (base_link -> marker offset) projected through the calibrated camera, with its Jacobian
// with respect to (x, y, yaw). A single camera constrains the pose on its own, because the marker's
// height is known. Also the pieces a filter needs around it: the marker from one view (ray through
// the pixel meets the marker's height plane) and each camera's time offset, estimated online.
#pragma once

#include "multicam_localization/camera/pinhole_camera.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace mcl::motion {

// A calibrated camera as the fusion filter sees it.
struct CameraModel {
  std::string name;
  camera::PinholeCamera camera;
  geometry::Transform T_map_camera = geometry::Transform::Identity();  // p_map = T * p_optical
  // > 0: the marker is a sphere of this radius and its blob centroid is the centre of its image
  // ellipse (pushed outwards from the projected centre): the prediction includes that offset.
  double marker_radius_m = 0.0;
};

// One blob of the marker's class in a frame: several when something else shares its colour.
struct MarkerCandidate {
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov_px2 = Eigen::Matrix2d::Identity();
  double area_px2 = 0.0;
  double exposure_offset_s = 0.0;  // its row's exposure after the frame's stamp (rolling shutter)
};
// The candidate a localizer uses: the one nearest the predicted pixel, or before there is a
// prediction the largest. -1 when there is none. (The gate then decides whether it is the marker.)
int pick_marker_candidate(const std::optional<Eigen::Vector2d>& predicted_px,
                          const std::vector<MarkerCandidate>& candidates);

struct MarkerProjection {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();                            // predicted blob centroid
  Eigen::Matrix<double, 2, 3> J_pose = Eigen::Matrix<double, 2, 3>::Zero();   // d pixel / d (x, y, yaw)
  Eigen::Matrix<double, 2, 3> J_point = Eigen::Matrix<double, 2, 3>::Zero();  // d pixel / d marker point (map)
  Eigen::Vector3d marker_map = Eigen::Vector3d::Zero();
};

// The marker's image for base_link at (x, y, yaw) in map. nullopt when the marker is not in front
// of the camera.
std::optional<MarkerProjection> project_marker(const CameraModel& camera, const Eigen::Vector3d& marker_offset_base,
                                               double x, double y, double yaw);

// The marker point from one view: the ray through `pixel` meets the plane z = height_m (map).
// The covariance carries the pixel covariance (first order) and height_variance_m2 along the ray.
// nullopt when the ray misses the plane (parallel, or the plane is behind the camera).
struct SingleViewFix {
  Eigen::Vector3d p_map = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_m2 = Eigen::Matrix3d::Zero();
};
/// The marker point at height_m (m, map z) seen at `pixel`, and its covariance (m^2); see SingleViewFix.
std::optional<SingleViewFix> marker_from_single_view(const CameraModel& camera, const Eigen::Vector2d& pixel,
                                                     const Eigen::Matrix2d& covariance_px2, double height_m,
                                                     double height_variance_m2 = 1e-4);

// A camera's timing: the offset of its stamps from the true exposure instants (a transport latency
// when stamps are receipt times, a clock offset when the camera stamps its frames) is a state of
// the fusion filter; this is its prior and random walk. An offset error dt moves the observed
// centroid by -u dt, u = d pixel / d t, the marker's image velocity.
struct TimeOffsetParams {
  double initial_offset_s = 0.0;
  double initial_std_s = 0.1;              // prior: stamps within ~0.1 s of the exposure
  double random_walk_s_per_sqrt_s = 1e-4;  // clock drift: 0.1 ms per sqrt(s)
  double min_image_speed_px_per_s = 20.0;  // slower marker images say too little for the jitter estimate
  double jitter_forgetting = 0.02;         // weight of a new sample in the jitter estimate
  double max_jitter_s = 0.1;
  // The jitter estimate's start (a saved estimate, ~time_offsets_file's jitter_s): without it a
  // warm start weighted a jittery receipt-stamped camera as a steady one until the estimate grew.
  double initial_jitter_s = 0.0;
  // Throws std::invalid_argument naming the field and its valid range.
  std::string validate() const;  // "" when valid; else every problem, "; "-separated
};

// The spread of a camera's per-frame offset around the filter's offset (receipt-time jitter),
// from each innovation's time misfit along u: its variance beyond what the pixel noise and the
// state's uncertainty explain.
class StampJitterEstimator {
 public:
  /// Starts the jitter at config.initial_jitter_s.
  /// @throws std::invalid_argument when config.validate() finds a problem.
  explicit StampJitterEstimator(const TimeOffsetParams& config = {});
  /// The estimated stamp jitter (s, a standard deviation), clamped to [0, max_jitter_s].
  double jitter_s() const;
  /// The number of samples taken (updates that returned true).
  int samples() const { return samples_; }
  // The covariance the jitter adds to an observation with image velocity u.
  Eigen::Matrix2d pixel_covariance(const Eigen::Vector2d& u_px_per_s) const;
  // Innovation r, its covariance S without the jitter term, image velocity u. Returns false when
  // the marker moved too slowly in the image to say anything (nothing changes then).
  bool update(const Eigen::Vector2d& innovation_px, const Eigen::Matrix2d& S_px2, const Eigen::Vector2d& u_px_per_s);

 private:
  TimeOffsetParams config_;
  double jitter_variance_s2_ = 0.0;
  int samples_ = 0;
};

// How far a camera's pixel covariance, as its detector models it, is off: image noise, compression,
// focus and lighting differ from camera to camera and from the conditions the model was fitted in.
// The filter scales the detector's covariance by k, estimated from the innovations across the
// marker's image motion (stamp jitter and time offset errors act only along it): k is moved until
// half of the normalized squared innovations (n.r)^2 / (n^T (H P H^T + k R) n) lie above the median
// of chi-square(1), 0.455 (a quantile tracker, as in stochastic approximation). A median, not a
// mean: the outliers the gate rejects barely move it.
struct PixelNoiseParams {
  // Off by default: with it the fused error grew, live (sim_pipeline.test 0.72 -> 8.0 mm) and offline
  // (mcloc evaluate, free-running, 0.5 m/s: 0.87 -> 1.10 mm), though NEES came closer to 1. A smaller
  // R lets errors the white pixel model does not hold (calibration, timing) through.
  bool adapt = false;       // false: k = 1, the detector's covariance as it comes
  double min_scale = 0.05;  // bounds on k (variance ratio)
  double max_scale = 20.0;
  double step = 0.01;  // change of ln k per sample once settled (larger at the start)
  // Throws std::invalid_argument naming the field and its valid range.
  std::string validate() const;  // "" when valid; else every problem, "; "-separated
};

class PixelNoiseScaleEstimator {
 public:
  /// Starts at k = 1. @throws std::invalid_argument when config.validate() finds a problem.
  explicit PixelNoiseScaleEstimator(const PixelNoiseParams& config = {});
  /// The current k (variance ratio) in [min_scale, max_scale]; 1 while adapt is false.
  double scale() const { return scale_; }
  /// The number of samples taken (updates that returned true).
  int samples() const { return samples_; }
  // Innovation r, the state's share of its covariance (H P H^T), the detector's covariance and the
  // marker's image velocity u. Returns false when a value is not finite (nothing changes then).
  bool update(const Eigen::Vector2d& innovation_px, const Eigen::Matrix2d& S_state_px2,
              const Eigen::Matrix2d& R_detector_px2, const Eigen::Vector2d& u_px_per_s);

 private:
  PixelNoiseParams config_;
  double scale_ = 1.0;
  int samples_ = 0;
};

}  // namespace mcl::motion

namespace mcl::motion {

// Per-camera time offsets as the localizer saves them beside the extrinsics:
//   cameras:
//     cam1: {time_offset_s: 0.0412, std_s: 0.0006, jitter_s: 0.0151}
struct SavedTimeOffset {
  double time_offset_s = 0.0, std_s = 0.0, jitter_s = 0.0;
};
/// The offsets as the YAML above (with a header comment), as parse_time_offsets_yaml reads it.
std::string time_offsets_to_yaml(const std::map<std::string, SavedTimeOffset>& offsets);
// Throws std::invalid_argument naming the camera and key on a malformed or non-finite entry.
std::map<std::string, SavedTimeOffset> parse_time_offsets_yaml(const std::string& text);
// The prior std of an offset started from a saved estimate age_s old: its std when saved, grown by
// the clock's random walk since (random_walk_s_per_sqrt_s, TimeOffsetParams's), never above
// max_std_s (the prior with no saved estimate).
double saved_offset_prior_std_s(const SavedTimeOffset& saved, double age_s, double random_walk_s_per_sqrt_s,
                                double max_std_s);
// A camera's timing started from a saved estimate age_s old (a warm start): the saved offset, its
// prior std from saved_offset_prior_std_s (never above timing's initial_std_s, the cold prior) and
// the saved stamp jitter clamped into [0, max_jitter_s]. The rest of timing is kept.
TimeOffsetParams warm_started(TimeOffsetParams timing, const SavedTimeOffset& saved, double age_s);

}  // namespace mcl::motion
