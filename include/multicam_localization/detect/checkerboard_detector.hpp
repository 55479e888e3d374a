// Checkerboard detector: cv::findChessboardCorners with CALIB_CB_FAST_CHECK on a downscaled copy
// (so a frame without a board is rejected in a few ms instead of the seconds the full-resolution
// search can take), then cv::cornerSubPix at full resolution. cv::findChessboardCornersSB is an
// option. Corners are returned in a canonical order (see canonical_corner_order).
#pragma once

#include "multicam_localization/detect/observation.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace mcl::detect {

struct CheckerboardParams {
  int cols = 9;  // inner corners per row
  int rows = 6;  // inner corners per column
  // The coarse search runs on a copy whose width is at most this (px); 0 = full resolution.
  int detect_max_width_px = 640;
  bool fast_check = true;  // cv::checkChessboard on the small copy first (CALIB_CB_FAST_CHECK's gate)
  // When the gate sees a board but the coarse quad search cannot assemble it (squares too small or
  // too foreshortened on the small copy), cv::findChessboardCornersSB (exhaustive) at full size.
  // Costs ~0.5-1 s, on frames with a board only.
  bool sb_fallback = true;
  bool use_sb = false;  // cv::findChessboardCornersSB (sector-based) instead
  // cornerSubPix half window (px, full res); 0 = from the board: ~0.3 x the smallest corner spacing,
  // clamped to 2..11.
  int subpix_half_window_px = 0;
  // cornerSubPix stop criterion (px moved per iteration). OpenCV's calibration sample, which made
  // opencv-doc's left_intrinsics.yml, used 0.1 with an 11 px half window.
  double subpix_epsilon_px = 0.001;
  // Diagonal of the covariance given to every corner (px^2): cornerSubPix residual scatter on real
  // boards is ~0.1 px rms.
  double corner_variance_px2 = 0.01;
};

/// Throws std::invalid_argument naming the bad field: cols or rows < 2, a negative size or variance,
/// subpix_epsilon_px <= 0.
void validate(const CheckerboardParams& params);

class CheckerboardDetector {
 public:
  explicit CheckerboardDetector(CheckerboardParams params);  // validates

  // 8-bit grey or BGR image. Returns detector "checkerboard", board_cols/rows set; when the board
  // is found, cols*rows observations (label = canonical index, class_name "checkerboard", pixel =
  // corner at full resolution, covariance = corner_variance_px2 * I); none otherwise.
  // Throws std::invalid_argument for an empty or unsupported image.
  ObservationSet detect(const cv::Mat& image) const;

  /// The parameters the detector was built with.
  const CheckerboardParams& params() const { return params_; }

 private:
  CheckerboardParams params_;
};

// The canonical order of a cols x rows corner grid (row-major input, as OpenCV returns it; OpenCV
// may start from any outer corner and, for square boards, swap rows and columns):
//  1. the grid is oriented like text read in the image: going along a row (index +1) then to the
//     next row (index +cols) turns clockwise on screen (x right, y down), i.e.
//     cross(row_dir, col_dir) > 0 - consistent with a right-handed board frame whose z points into
//     the board, as cv::calibrateCamera's object points (i * s, j * s, 0) assume;
//  2. among the orientations allowed by 1 (two for cols != rows, four for a square grid), corner 0
//     is the outer corner with the smallest x + y (nearest the image's top-left).
// Returns the reordered corners. Throws std::invalid_argument when corners.size() != cols * rows.
std::vector<cv::Point2f> canonical_corner_order(const std::vector<cv::Point2f>& corners, int cols, int rows);

}  // namespace mcl::detect
