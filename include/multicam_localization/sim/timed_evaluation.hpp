// Offline evaluation of the localization with each camera on its own clock (CameraTiming): every
// camera renders at its own exposure instants, its frames are stamped as mjpeg_camera stamps them
// (the camera's X-Timestamp when it sends one, else the receipt time minus ~latency_s) and reach
// the localizer at their arrival. Two estimators run on the same frames and wheel ticks:
//  - per-camera projection updates at each frame's own stamp, with online time offsets (the
//    localizer with ~cameras);
//  - the former pipeline: approximate-time grouping of the cameras (window sync_window_s), a
//    triangulated fix per group stamped at its earliest member, then fusion of the fixes.
// `mcloc evaluate --fusion --timing NAME` prints the summary.
#pragma once

#include "multicam_localization/motion/fusion_evaluation.hpp"
#include "multicam_localization/sim/camera_timing.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

namespace mcl::sim {

struct TimedEvaluationOptions {
  double start_s = 0.0;
  double duration_s = 60.0;
  double receipt_latency_s = 0.0;  // mjpeg_camera's ~latency_s (subtracted from receipt stamps)
  double sync_window_s = 0.03;     // the triangulator's approximate-time window (former pipeline)
  double tick_rate_hz = 50.0;      // sim_lab's wheel_ticks
  // The wheel driver's stalls (WheelTickTiming::stall_probability; 0, the default: a steady driver).
  double tick_stall_probability = 0.0;
  double offset_settle_s = 30.0;  // time offsets are scored after this much of the run
  bool sphere_correction = true;
  uint64_t timing_seed = 1;
  double slip_variance_m2_per_m = motion::WheelNoise{}.slip_variance_m2_per_m;  // the filter's wheel noise
  bool estimate_wheel_scale = true;  // FusionParams::estimate_wheel_scale of both estimators
  bool adapt_pixel_noise = false;    // PixelNoiseParams::adapt (the localizer's ~adapt_pixel_noise)
  double time_offset_hold_s = motion::FusionParams{}.time_offset_hold_s;  // ~time_offset_hold_s
  // Start both estimators at the true pose (an operator's initialpose); false: from the first
  // camera views and the yaw from the motion, as the localizer starts in a lab.
  bool initialize_from_truth = true;
  // The estimators' camera poses (map -> optical) by camera name, e.g. from a calibration; the
  // cameras not in it keep their true pose. Empty: every camera's true pose.
  std::map<std::string, geometry::Transform> estimator_camera_poses;
  // A warm start: the estimator's time offsets start from these saved estimates (the localizer's
  // ~time_offsets_file: offset, its std, the stamp jitter) by camera name; the others start cold.
  std::map<std::string, motion::SavedTimeOffset> estimator_time_offsets;
  // With it: the wheel noise the filter assumes besides the scales (config/robot.yaml's).
  double random_slip_variance_m2_per_m = 1e-6;
  double scale_random_walk_per_sqrt_m = motion::WheelNoise{}.scale_random_walk_per_sqrt_m;
  // With the lab's rolling shutter: give the estimator each observation at stamp + its row's
  // exposure offset (detect::exposure_time_s) rather than at the frame's stamp.
  bool rolling_shutter_compensation = true;
  // A detection farther than this from the marker's true projection (at its row's exposure) is a
  // false positive (a distractor, an occluder's edge).
  double false_positive_px = 8.0;
};

// One camera frame as the host sees it.
struct TimedFrame {
  int camera = 0;
  int64_t index = 0;
  double exposure_s = 0.0, stamp_s = 0.0, arrival_s = 0.0;
  bool camera_stamp = false;  // stamped by the camera's clock (else the receipt time)
  // Every marker-coloured blob: the localizer picks among them (pick_marker_candidate); the fields
  // below describe the largest (the former pipeline's choice, and the false-positive count).
  std::vector<motion::MarkerCandidate> candidates;
  bool detected = false;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // the marker blob's centroid (raw)
  Eigen::Matrix2d covariance_px2 = Eigen::Matrix2d::Identity();
  Eigen::Vector3d truth_m = Eigen::Vector3d::Zero();  // marker at the exposure instant
  bool marker_visible = false;                        // truth: the camera sees the marker (not occluded, in the image)
  bool false_positive = false;                        // detected, but farther than false_positive_px from the truth
};

// Renders, encodes, decodes and detects every frame that arrives (dropped ones are skipped).
std::vector<TimedFrame> observe_timed(const Lab& lab, const std::vector<CameraTiming>& timing,
                                      const TimedEvaluationOptions& options);

// Both estimators on `frames`, odometry-only, per-camera offsets against truth, rates. track, when
// given, receives the localizer's estimate against the truth at every wheel tick.
nlohmann::json evaluate_timed(const Lab& lab, const std::vector<CameraTiming>& timing,
                              const std::vector<TimedFrame>& frames, const TimedEvaluationOptions& options,
                              std::vector<motion::EvaluatedSample>* track = nullptr);

}  // namespace mcl::sim
