// Board views collected live from several cameras while someone waves the board (the
// extrinsic_calibrator's rig mode): detection per frame, progress (views, image coverage, camera
// pairs linked), and the solve with frames matched by stamp. ROS-free; thread-safe.
#pragma once

#include "multicam_localization/calib/rig_solver.hpp"
#include "multicam_localization/calib/rig_sources.hpp"

#include <mutex>
#include <string>
#include <vector>

namespace mcl::calib {

class RigCollector {
 public:
  /// Collects views of `target` from `cameras` (add_frame's `camera` indexes them); frames within
  /// sync_window_s (s) are one instant. Throws std::invalid_argument for fewer than 2 cameras or a
  /// window <= 0.
  RigCollector(TargetSpec target, std::vector<std::string> cameras, double sync_window_s);

  // Detects the board in one frame of camera `camera` (8-bit grey or BGR) stamped stamp_s.
  // Returns whether a view was kept.
  bool add_frame(int camera, double stamp_s, const cv::Mat& image);

  struct Progress {
    std::vector<int> views;
    std::vector<double> coverage;                     // fraction of 4x4 image cells a view's corners reached
    std::vector<std::pair<std::string, int>> linked;  // "camA-camB", instants seen by both
  };
  /// What has been collected so far: per camera its views and coverage, and the linked camera pairs.
  Progress progress() const;

  // Matches the views by stamp (window) and solves; intrinsics[k] for camera k (nullopt: estimated).
  RigSolution solve(const std::vector<std::optional<camera::CameraCalibration>>& intrinsics,
                    const RigSolveOptions& options = {}) const;

 private:
  TargetDetector detector_;
  std::vector<std::string> cameras_;
  double window_s_;
  mutable std::mutex mutex_;
  std::vector<std::vector<FrameKey>> keys_;
  std::vector<std::vector<TargetView>> views_;
  std::vector<cv::Size> sizes_;
  std::vector<std::vector<bool>> cells_;
};

}  // namespace mcl::calib
