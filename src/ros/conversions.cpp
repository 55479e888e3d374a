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

multicam_localization::Observations to_observations_msg(const detect::ObservationSet& set) {
  multicam_localization::Observations msg;
  msg.header.stamp.fromSec(set.stamp_s);
  msg.header.frame_id = set.frame_id;
  msg.camera_name = set.camera_name;
  msg.image_width = static_cast<uint32_t>(set.image_width);
  msg.image_height = static_cast<uint32_t>(set.image_height);
  msg.detector = set.detector;
  msg.board_cols = static_cast<uint32_t>(set.board_cols);
  msg.board_rows = static_cast<uint32_t>(set.board_rows);
  msg.observations.reserve(set.observations.size());
  for (const auto& o : set.observations) {
    multicam_localization::Observation m;
    m.label = o.label;
    m.class_name = o.class_name;
    m.x_px = o.pixel.x();
    m.y_px = o.pixel.y();
    m.covariance_px2 = {o.covariance_px2(0, 0), o.covariance_px2(0, 1), o.covariance_px2(1, 0), o.covariance_px2(1, 1)};
    m.corners_px.reserve(2 * o.corners.size());
    for (const auto& c : o.corners) {
      m.corners_px.push_back(c.x());
      m.corners_px.push_back(c.y());
    }
    m.score = o.score;
    m.area_px2 = o.area_px2;
    msg.observations.push_back(std::move(m));
  }
  return msg;
}

detect::ObservationSet from_observations_msg(const multicam_localization::Observations& msg) {
  detect::ObservationSet set;
  set.stamp_s = msg.header.stamp.toSec();
  set.frame_id = msg.header.frame_id;
  set.camera_name = msg.camera_name;
  set.image_width = static_cast<int>(msg.image_width);
  set.image_height = static_cast<int>(msg.image_height);
  set.detector = msg.detector;
  set.board_cols = static_cast<int>(msg.board_cols);
  set.board_rows = static_cast<int>(msg.board_rows);
  set.observations.reserve(msg.observations.size());
  for (const auto& m : msg.observations) {
    detect::Observation o;
    o.label = m.label;
    o.class_name = m.class_name;
    o.pixel = {m.x_px, m.y_px};
    o.covariance_px2 << m.covariance_px2[0], m.covariance_px2[1], m.covariance_px2[2], m.covariance_px2[3];
    for (size_t i = 0; i + 1 < m.corners_px.size(); i += 2) o.corners.emplace_back(m.corners_px[i], m.corners_px[i + 1]);
    o.score = m.score;
    o.area_px2 = m.area_px2;
    set.observations.push_back(std::move(o));
  }
  return set;
}

}  // namespace mcl::ros_glue
