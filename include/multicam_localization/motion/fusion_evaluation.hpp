// Offline fusion run against ground truth: raw wheel counters -> DiffDriveOdometry -> FusionFilter
// with position fixes, played in arrival order, scored against the truth. Used by `mcloc fuse`,
// bench_fusion and (for `mcloc evaluate --fusion`) by whoever has ticks, fixes and truth of a run.
#pragma once

#include "multicam_localization/motion/fusion_filter.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace mcl::motion {

struct TickRecord {
  double t;
  int32_t left, right;  // raw counters as wired
};
struct FixRecord {
  double t;             // capture stamp
  double arrival_t;     // when the localizer gets it (>= t); NaN means t (no latency)
  Eigen::Vector3d p_m;  // marker in map
  Eigen::Matrix3d cov_m2;
};
// One camera's marker centroid (FusionFilter::add_camera_observation) and when it arrives.
struct CameraObservationRecord {
  int camera = 0;          // index into FusionInputs::cameras
  double stamp_s = 0.0;    // the frame's stamp (camera clock or receipt time)
  double arrival_s = 0.0;  // when the localizer gets it
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov_px2 = Eigen::Matrix2d::Identity();
  // Non-empty: every marker-coloured blob of the frame; the one used is picked when the filter gets
  // it, as the localizer node does (pick_marker_candidate), and pixel_px / cov_px2 are ignored.
  // Each is stamped stamp_s + its exposure_offset_s.
  std::vector<MarkerCandidate> candidates;
};
struct CameraSetup {
  CameraModel model;
  TimeOffsetParams timing;
};
struct TruthRecord {
  double t;
  Pose2D map_base;
};

struct EvaluationOptions {
  // Start the filter at the true pose (an operator's initialpose) instead of the first fix with
  // config.initial_yaw_rad; the odometry-only track always starts at the true pose.
  bool initialize_from_truth = true;
  double initial_std_m = 0.01, initial_yaw_std_rad = 0.01;
  double nees_skip_s = 1.0;  // leave the initial transient out of the NEES mean
  bool keep_trajectory = false;
};

struct EvaluatedSample {
  double t;
  Pose2D truth, fused, odometry;
  Eigen::Matrix3d fused_cov;
};

struct CameraEvaluation {
  std::string name;
  CameraFusionStats stats;
  double time_offset_s = 0.0, time_offset_std_s = 0.0, jitter_s = 0.0;
  double pixel_noise_scale = 1.0;
};

struct FusionEvaluation {
  double fused_rms_m = 0.0;  // position error of base_link at every odometry sample
  double fused_max_m = 0.0;
  double vision_rms_m = 0.0;    // the raw fixes: marker error in the horizontal plane
  double odometry_rms_m = 0.0;  // dead reckoning from the true start
  double odometry_final_m = 0.0;
  double nees_mean = 0.0;           // (x, y, yaw): 3 for a consistent filter
  double nees_position_mean = 0.0;  // (x, y) alone: 2
  double nees_yaw_mean = 0.0;       // yaw alone: 1
  int samples = 0;
  Eigen::Vector2d wheel_scale_errors = Eigen::Vector2d::Zero();  // the filter's (left, right) at the end
  Eigen::Vector2d wheel_scale_std = Eigen::Vector2d::Zero();
  FusionStats stats;
  std::vector<CameraEvaluation> cameras;  // with camera observations
  std::vector<EvaluatedSample> trajectory;
};

// Everything a run gives the localizer: wheel ticks, position fixes and/or camera observations,
// and the truth to score against.
struct FusionInputs {
  std::vector<TickRecord> ticks;  // sorted by time
  std::vector<FixRecord> fixes;   // any order (played by arrival)
  std::vector<CameraSetup> cameras;
  std::vector<CameraObservationRecord> observations;  // any order (played by arrival)
  std::vector<TruthRecord> truth;                     // sorted by time
};
/// Plays `inputs` through a FusionFilter (fixes and observations by arrival, before the tick they precede)
/// and scores it against the truth. @throws std::invalid_argument on empty or unsorted ticks or truth, or an
/// observation of a camera not in inputs.cameras.
FusionEvaluation evaluate_fusion(const FusionParams& config, const FusionInputs& inputs,
                                 const EvaluationOptions& options = {});

// ticks and truth sorted by time (truth is interpolated linearly at tick and fix times and must
// cover them); fixes in any order (played by arrival). Throws std::invalid_argument on empty or
// unsorted input.
FusionEvaluation evaluate_fusion(const FusionParams& config, const std::vector<TickRecord>& ticks,
                                 const std::vector<FixRecord>& fixes, const std::vector<TruthRecord>& truth,
                                 const EvaluationOptions& options = {});

// Truth pose at time t (linear interpolation, yaw along the short way); clamps outside the range.
Pose2D interpolate_truth(const std::vector<TruthRecord>& truth, double t);

}  // namespace mcl::motion
