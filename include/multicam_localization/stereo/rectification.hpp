// Stereo calibration (a left and a right camera_info, with R and P as cv::stereoRectify and
// camera_calibration write them), the rectified geometry it implies, and the rectification maps.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"

#include <opencv2/core.hpp>

#include <string>

namespace mcl::stereo {

struct StereoCalibration {
  camera::CameraCalibration left;
  camera::CameraCalibration right;
};

// What the rectified pair measures: one focal length and principal point per view, and the
// baseline from the right projection matrix (P_right(0,3) = -fx * baseline, REP-104 / camera_info).
struct RectifiedGeometry {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0;
  double cx = 0, cy = 0;  // left view
  double cx_right = 0;    // right view (differs from cx unless rectified with CALIB_ZERO_DISPARITY)
  double baseline_m = 0;

  // d = fx * B / Z + (cx - cx_right): the disparity offset that rectification without
  // CALIB_ZERO_DISPARITY leaves.
  double disparity_offset_px() const { return cx - cx_right; }
  // Depth of a disparity in pixels; +inf for disparities at or below the offset (points at infinity).
  double depth_m(double disparity_px) const;
  // Disparity of a depth (inverse of depth_m).
  double disparity_px(double depth_m) const;
};

// From the two rectified projection matrices. Throws std::invalid_argument when they do not
// describe a horizontal rectified pair (zero baseline, different fx/fy/cy, right view not to
// the right of the left one).
RectifiedGeometry rectified_geometry(const StereoCalibration& calib);

// stereo.yaml: `left:` and `right:`, each either the path of a camera_info YAML file (relative to
// stereo.yaml's folder) or the camera_info content inline. Throws std::runtime_error naming the
// file and the key.
StereoCalibration read_stereo_calibration_file(const std::string& path);
StereoCalibration parse_stereo_calibration_yaml(const std::string& yaml_text, const std::string& base_dir);

// A stereo pair already rectified by someone else (Middlebury, a rectified camera driver): both
// views K = [f 0 cx; 0 f cy], no distortion, R = I, P_right(0,3) = -f * baseline.
StereoCalibration rectified_pair_calibration(int width, int height, double f_px, double cx, double cy,
                                             double baseline_m, double cx_right);

// The calibration of the same cameras at images resized by `scale` (K, P rows 0-1, size).
StereoCalibration scale_calibration(const StereoCalibration& calib, double scale);

// Rectification maps, computed once from the calibration (fixed-point CV_16SC2 + CV_16UC1, which
// cv::remap processes about twice as fast as float maps), applied per frame.
class Rectifier {
 public:
  // Throws std::invalid_argument when the calibration is inconsistent (see rectified_geometry,
  // CameraCalibration::validate, different image sizes).
  explicit Rectifier(const StereoCalibration& calib);

  // Converts to grey if needed and remaps both views (bilinear). Outputs are reused when their size
  // and type already match. Throws std::invalid_argument when an image size differs from the
  // calibration's.
  void rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left_rect, cv::Mat& right_rect);
  // True when both views have no distortion and R = I: remap is skipped (only the grey conversion).
  bool is_identity() const { return identity_; }
  const RectifiedGeometry& geometry() const { return geometry_; }
  const StereoCalibration& calibration() const { return calib_; }

 private:
  StereoCalibration calib_;
  RectifiedGeometry geometry_;
  bool identity_ = false;
  cv::Mat left_map1_, left_map2_, right_map1_, right_map2_;
  cv::Mat left_grey_, right_grey_;
};

}  // namespace mcl::stereo
