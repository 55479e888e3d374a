// Offline evaluation of the localization on the simulated lab, with no ROS: render each camera,
// encode and decode JPEG (as the streams do), detect the marker blob, triangulate with the true
// calibration, compare with the ground truth and with the Cramer-Rao bound. `mcloc evaluate` prints
// the summary. Per-frame results are kept in a struct so other stages (e.g. odometry fusion) can be
// evaluated on the same frames.
#pragma once

#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/geometry/triangulation.hpp"
#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/motion/robot_params.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <nlohmann/json_fwd.hpp>

#include <optional>
#include <vector>

namespace mcl::sim {

struct EvaluationOptions {
  int frames = 100;
  double frame_period_s = 0.1;  // the lab's 100 ms camera period
  double start_s = 0.0;
  // Correct each blob centroid for the sphere's perspective (its image is an ellipse whose centre
  // is pushed outwards from the projected centre; see geometry::sphere_centroid_offset_px).
  bool sphere_correction = true;
  geometry::TriangulationOptions triangulation;  // the default pipeline (all inliers, weighted)
};

// The lab robot's parameters as the motion module takes them (ticks, radius, axle, inversions,
// marker), with the filter's wheel noise model.
motion::RobotParams robot_params_of(const Lab& lab,
                                    double slip_variance_m2_per_m = motion::WheelNoise{}.slip_variance_m2_per_m);

// The lab's wheel counters and true base pose every 1/rate_hz from t0_s to t1_s (inclusive), as
// the fusion evaluation takes them (inputs.ticks, inputs.truth; fixes and cameras left empty).
motion::FusionInputs lab_ticks_and_truth(const Lab& lab, double t0_s, double t1_s, double rate_hz);
// The same at the given sample instants (sorted), e.g. wheel_tick_times of a stalling driver.
motion::FusionInputs lab_ticks_and_truth(const Lab& lab, const std::vector<double>& times_s);

// A finite number, or JSON null (NaN/inf: "not measured").
nlohmann::json number_or_null(double v);

// The marker's colour class for the blob detector, from the lab's marker colour.
detect::BlobDetectorParams marker_blob_params(const LabParams& config);

struct CameraSample {
  bool visible = false;                                  // the marker's centre is in the image and unoccluded (truth)
  bool detected = false;                                 // the detector found the marker's class
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();       // detected centroid (corrected if enabled)
  Eigen::Vector2d true_pixel = Eigen::Vector2d::Zero();  // projection of the true centre
  Eigen::Vector2d sphere_offset_px = Eigen::Vector2d::Zero();  // ellipse centre - projected centre (truth)
  Eigen::Matrix2d covariance_px2 = Eigen::Matrix2d::Zero();    // the detector's
};

struct FrameResult {
  double t_s = 0.0;
  Eigen::Vector3d truth_m = Eigen::Vector3d::Zero();  // marker centre in map
  std::vector<CameraSample> cameras;
  geometry::TriangulationResult fix;               // the pipeline (options.triangulation)
  geometry::TriangulationResult fix_uncorrected;   // same, centroids without the sphere correction
  geometry::TriangulationResult fix_fixed_height;  // known marker height
  geometry::TriangulationResult fix_best_pair;     // the pair with the smallest predicted variance
  std::optional<Eigen::Vector3d> fix_all_dlt;      // plain linear DLT on every detection (no weights, no gate)
  // Linear DLT of every camera pair (a < b, row-major order of pairs), the source report's approach.
  std::vector<std::optional<Eigen::Vector3d>> pair_dlt;
  double fix_time_us = 0.0;  // the pipeline's triangulate() call
};

/// Renders, detects and triangulates options.frames frames, options.frame_period_s apart from
/// options.start_s, each with its truth. @throws std::invalid_argument when options.frames <= 0.
std::vector<FrameResult> run_evaluation(const Lab& lab, const EvaluationOptions& options);

// Summary JSON: frames, fixes, rms_m, crlb_rms_m, ratio, max_m, us_per_fix and the comparisons
// (see the implementation's comments and README for each key).
nlohmann::json summarize_evaluation(const Lab& lab, const std::vector<FrameResult>& frames,
                                    const EvaluationOptions& options);

}  // namespace mcl::sim
