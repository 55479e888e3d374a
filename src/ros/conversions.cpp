#include "multicam_localization/ros/conversions.hpp"

#include <Eigen/Geometry>

#include <stdexcept>

namespace mcl::ros_glue {

sensor_msgs::CameraInfo to_camera_info_msg(const camera::CameraCalibration& calib) {
  sensor_msgs::CameraInfo msg;
  msg.width = static_cast<uint32_t>(calib.width);
  msg.height = static_cast<uint32_t>(calib.height);
  msg.distortion_model = calib.distortion_model;
  msg.D = calib.D;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      msg.K[r * 3 + c] = calib.K(r, c);
      msg.R[r * 3 + c] = calib.R(r, c);
    }
    for (int c = 0; c < 4; ++c) msg.P[r * 4 + c] = calib.P(r, c);
  }
  return msg;
}

camera::CameraCalibration from_camera_info_msg(const sensor_msgs::CameraInfo& msg) {
  camera::CameraCalibration calib;
  calib.width = static_cast<int>(msg.width);
  calib.height = static_cast<int>(msg.height);
  calib.distortion_model = msg.distortion_model;
  calib.D = msg.D;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      calib.K(r, c) = msg.K[r * 3 + c];
      calib.R(r, c) = msg.R[r * 3 + c];
    }
    for (int c = 0; c < 4; ++c) calib.P(r, c) = msg.P[r * 4 + c];
  }
  if (const std::string problem = calib.validate(); !problem.empty()) {
    throw std::runtime_error("camera_info is not a usable calibration: " + problem);
  }
  return calib;
}

geometry_msgs::Transform to_transform_msg(const geometry::Transform& T) {
  geometry_msgs::Transform msg;
  msg.translation.x = T.translation().x();
  msg.translation.y = T.translation().y();
  msg.translation.z = T.translation().z();
  const Eigen::Quaterniond q(T.linear());
  msg.rotation.x = q.x();
  msg.rotation.y = q.y();
  msg.rotation.z = q.z();
  msg.rotation.w = q.w();
  return msg;
}

geometry::Transform from_transform_msg(const geometry_msgs::Transform& msg) {
  const Eigen::Quaterniond q(msg.rotation.w, msg.rotation.x, msg.rotation.y, msg.rotation.z);
  return geometry::make_transform(q.normalized().toRotationMatrix(),
                                  Eigen::Vector3d(msg.translation.x, msg.translation.y, msg.translation.z));
}

}  // namespace mcl::ros_glue
