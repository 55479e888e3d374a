// Collects chessboard views from a live camera for intrinsic calibration, as ROS camera_calibration
// does: a frame is kept only when the full board is found, it is sharp, and its (x, y, size, skew)
// differs enough from every stored view. Not thread-safe: the node guards it with a mutex.
#pragma once

#include "multicam_localization/calib/intrinsic.hpp"

#include <opencv2/core.hpp>

#include <cmath>
#include <string>
#include <vector>

namespace mcl::calib {

struct CollectorOptions {
  double min_view_distance = 0.2;  // L1 distance in (x, y, size, skew) to every stored view
  // Variance of the Laplacian inside the board's bounding box (grey levels^2); below = blurred.
  double min_sharpness = 20.0;
  int max_views = 60;
  // Refit after each added view once this many are stored, for the progress's RMS estimate.
  int estimate_after_views = 6;
};

enum class FrameVerdict { kAdded, kNoBoard, kBlurred, kDuplicate, kFull, kWrongSize };
/// The verdict's name: "added", "no_board", "blurred", "duplicate", "full" or "wrong_size".
const char* name_of(FrameVerdict v);

struct CollectorProgress {
  int frames = 0, added = 0, no_board = 0, blurred = 0, duplicates = 0, wrong_size = 0;
  Coverage coverage;
  double rms_estimate_px = std::nan("");  // NaN until estimate_after_views views
  /// The number of views kept (= added).
  int views() const { return added; }
};

class ViewCollector {
 public:
  /// Collects views of `board`, calibrating with `options`. Throws std::invalid_argument for a bad board.
  ViewCollector(BoardSpec board, IntrinsicOptions options, CollectorOptions collector = {});

  // Detects the board (fast check on a downscaled copy) and decides. 8-bit grey or BGR.
  FrameVerdict add_frame(const cv::Mat& image);
  // Same decision for corners found elsewhere; sharpness < 0 = not measured.
  FrameVerdict add_corners(const std::vector<cv::Point2f>& corners, cv::Size image_size, double sharpness = -1.0);

  /// Frame counts by verdict, the kept views' coverage and the RMS estimate.
  const CollectorProgress& progress() const { return progress_; }
  /// The corners of every kept view, in the order added.
  const std::vector<std::vector<cv::Point2f>>& views() const { return views_; }
  /// Size of the kept views' images; empty until a view is kept.
  cv::Size image_size() const { return size_; }
  // Calibrates from the stored views (throws like calibrate_intrinsics).
  IntrinsicResult calibrate(const std::string& camera_name) const;
  void reset();
  // New thresholds and calibration options (dynamic_reconfigure); the views kept so far stay.
  void set_options(const IntrinsicOptions& options, const CollectorOptions& collector);
  const IntrinsicOptions& options() const { return options_; }
  const CollectorOptions& collector_options() const { return collector_; }

 private:
  BoardSpec board_;
  IntrinsicOptions options_;
  CollectorOptions collector_;
  cv::Size size_;
  std::vector<std::vector<cv::Point2f>> views_;
  std::vector<ViewParams> params_;
  CollectorProgress progress_;
};

}  // namespace mcl::calib
