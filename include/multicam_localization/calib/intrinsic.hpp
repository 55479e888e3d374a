// Intrinsic calibration from chessboard views (cv::calibrateCamera / cv::fisheye::calibrate), with
// per-view errors, outlier-view rejection, ROS camera_calibration style coverage statistics and the
// focal-length sanity check of the source report (seed 001, eq. 6).
#pragma once

#include "multicam_localization/calib/board.hpp"
#include "multicam_localization/camera/camera_info.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mcl::calib {

struct IntrinsicOptions {
  bool fix_aspect_ratio = false;  // CALIB_FIX_ASPECT_RATIO: fx/fy held at aspect_ratio
  double aspect_ratio = 1.0;
  bool zero_tangential = false;      // CALIB_ZERO_TANGENT_DIST
  bool fix_principal_point = false;  // CALIB_FIX_PRINCIPAL_POINT (at the image centre)
  bool rational_model = false;       // CALIB_RATIONAL_MODEL: k1..k6 (ROS rational_polynomial)
  bool fix_k3 = false;               // CALIB_FIX_K3
  bool fisheye = false;              // cv::fisheye model (ROS "equidistant", k1..k4)
  // A view whose RMS exceeds max(outlier_factor * median view RMS, outlier_min_rms_px) is dropped
  // and the calibration rerun (at most max_rejection_rounds times); 0 disables the rejection.
  double outlier_factor = 3.0;
  double outlier_min_rms_px = 0.5;
  int max_rejection_rounds = 2;
  int min_views = 3;
  // Seed 001 eq. 6: fx_expected = width_px * focal_length_mm / sensor_width_mm. Both 0 = no check.
  double focal_length_mm = 0.0;
  double sensor_width_mm = 0.0;
  double focal_tolerance_fraction = 0.08;  // the report allowed 100 px of 1255 px

  // OpenCV calibrateCamera flags (or cv::fisheye flags when fisheye) these options stand for.
  int opencv_flags() const;
};

// Coverage of the image by a set of board views, as ROS camera_calibration measures it: each view
// gives (x, y, size, skew) in 0..1; the coverage per axis is the spanned range divided by
// camera_calibration's required range (0.7, 0.7, 0.4, 0.5), clamped to 1 (x and y ranges are
// measured from their minimum, size and skew from 0).
struct ViewParams {
  double x = 0, y = 0, size = 0, skew = 0;
};
struct Coverage {
  double x = 0, y = 0, size = 0, skew = 0;
  /// True when every axis reaches camera_calibration's required range (all four at 1).
  bool good_enough() const { return x >= 1.0 && y >= 1.0 && size >= 1.0 && skew >= 1.0; }
};
/// One view's (x, y, size, skew) from its corners. Throws std::invalid_argument when their count is
/// not board.corner_count().
ViewParams view_params(const std::vector<cv::Point2f>& corners, const BoardSpec& board, cv::Size image_size);
/// Coverage of a set of views (all 0 for none).
Coverage coverage_of(const std::vector<ViewParams>& views);
// camera_calibration's duplicate test: the L1 distance of the view's params to every stored view
// must exceed min_distance (0.2 there).
bool adds_coverage(const ViewParams& candidate, const std::vector<ViewParams>& stored, double min_distance = 0.2);

struct FocalCheck {
  bool checked = false;
  bool ok = true;
  double expected_fx_px = 0.0;
  double deviation_px = 0.0;
  std::string message;
};
// Seed 001 eq. 6. Not checked (checked = false) when focal_length_mm or sensor_width_mm is 0.
FocalCheck check_focal_length(double fx_px, int image_width_px, double focal_length_mm, double sensor_width_mm,
                              double tolerance_fraction);

struct IntrinsicResult {
  camera::CameraCalibration calibration;  // K, D, distortion_model, P = [K|0]
  double rms_px = 0.0;                    // over the used views (calibrateCamera's return value)
  std::vector<int> used_views;            // indices into the input views
  std::vector<int> rejected_views;
  std::vector<double> per_view_rms_px;          // one per used view, same order
  std::vector<double> initial_per_view_rms_px;  // every input view, from the first pass
  std::vector<cv::Vec3d> rvecs, tvecs;          // board -> camera per used view
  std::vector<double> std_dev_intrinsics;       // fx fy cx cy k1 k2 p1 p2 k3 ... (pinhole only)
  Coverage coverage;                            // of the used views
  FocalCheck focal_check;
  std::vector<std::string> warnings;
  int flags = 0;
};

// Calibrates from the corners of each view (each must hold board.corner_count() points).
// Throws std::invalid_argument on unusable input (too few views, wrong corner count, NaN) and
// std::runtime_error when the optimisation fails or returns a non-finite result.
IntrinsicResult calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size,
                                     const BoardSpec& board, const IntrinsicOptions& options,
                                     const std::string& camera_name = "camera");

}  // namespace mcl::calib
