// Calibration of one camera as sensor_msgs/CameraInfo carries it, and its YAML file in
// camera_info_manager's format (the files camera_calibration writes and camera drivers load).
#pragma once

#include "multicam_localization/camera/pinhole_camera.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mcl::camera {

struct CameraCalibration {
  std::string camera_name;
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::string distortion_model = "plumb_bob";
  std::vector<double> D = std::vector<double>(5, 0.0);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // rectification (identity for a monocular camera)
  Eigen::Matrix<double, 3, 4> P = Eigen::Matrix<double, 3, 4>::Zero();  // projection after rectification

  // P = [K | 0], as monocular calibration tools write it.
  void set_monocular_projection();
  PinholeCamera pinhole() const;
  // Empty string when consistent; otherwise what is wrong (sizes, non-finite values, K shape).
  std::string validate() const;
};

// Parses the YAML text of a camera_info file. Throws std::runtime_error naming the missing or
// malformed key.
CameraCalibration parse_camera_info_yaml(const std::string& yaml_text);
CameraCalibration read_camera_info_file(const std::string& path);

// What a calibration must satisfy before it is saved (set_camera_info): everything validate()
// checks, plus a distortion model known by name with exactly its number of coefficients
// (plumb_bob 5, rational_polynomial 8), every coefficient finite, R a rotation, and the principal
// point inside the image, allowing principal_point_margin (a fraction of the size) beyond its
// edges for cropped sensors. Empty when acceptable; otherwise the field and what is wrong with it
// ("camera_matrix fx = -3: must be > 0").
std::string check_calibration_to_save(const CameraCalibration& calib, double principal_point_margin = 0.1);

/// camera_info YAML text of calib (what parse_camera_info_yaml reads), doubles to 17 significant digits;
/// an empty camera_name is written as "camera". Does not validate.
std::string camera_info_to_yaml(const CameraCalibration& calib);
// Atomic write (temp file, fsync, rename), the previous file kept as <path>.bak. Refuses
// (std::runtime_error) what validate() refuses; callers taking a calibration from outside (the
// set_camera_info service) check it with check_calibration_to_save() first.
void write_camera_info_file(const std::string& path, const CameraCalibration& calib);

}  // namespace mcl::camera
