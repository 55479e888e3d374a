// Stereo calibration and rectification (seed 002 section 4.1): each camera's intrinsics, then
// cv::stereoCalibrate for the right camera's pose relative to the left, then cv::stereoRectify.
// The results are camera_info files as stereo_image_proc reads them: R = rectification rotation,
// P = rectified projection with P_right(0,3) = -fx' * baseline.
#pragma once

#include "multicam_localization/calib/intrinsic.hpp"

#include <Eigen/Core>

namespace mcl::calib {

struct StereoOptions {
  IntrinsicOptions intrinsics;     // for both cameras (outlier_factor is applied per camera)
  bool refine_intrinsics = false;  // let stereoCalibrate adjust K/D (CALIB_USE_INTRINSIC_GUESS) instead of fixing them
  double alpha = 0.0;              // stereoRectify free scaling: 0 = only valid pixels, 1 = all source pixels
};

struct StereoResult {
  camera::CameraCalibration left, right;            // with R and P filled for rectification
  double rms_px = 0.0;                              // stereoCalibrate's RMS over both images
  std::vector<double> per_view_rms_px;              // mean of left and right per used pair
  double left_rms_px = 0.0, right_rms_px = 0.0;     // monocular calibrations
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // p_right = R p_left + T
  Eigen::Vector3d T = Eigen::Vector3d::Zero();
  double baseline_m = 0.0;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();  // disparity-to-depth (stereoRectify)
  int pairs_used = 0;
};

// The two cameras of a rig see the board with nearly the same in-image orientation, but a detector
// may start each grid at a different outer corner. Returns `right` reordered (identity or 180 deg,
// plus the quarter turns for a square grid) so that its row and column directions agree with
// `left`'s, i.e. corner k is the same physical corner in both.
std::vector<cv::Point2f> align_grid_order(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right,
                                          const BoardSpec& board);

// left_views[i] and right_views[i] are the corners of the same board pose (same order as
// board_object_points). Pairs where either side is empty are skipped. Throws like
// calibrate_intrinsics.
StereoResult calibrate_stereo(const std::vector<std::vector<cv::Point2f>>& left_views,
                              const std::vector<std::vector<cv::Point2f>>& right_views, cv::Size image_size,
                              const BoardSpec& board, const StereoOptions& options = {},
                              const std::string& left_name = "left", const std::string& right_name = "right");

}  // namespace mcl::calib
