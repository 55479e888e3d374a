#include "multicam_localization/ros/conversions.hpp"

#include <Eigen/Geometry>

#include <stdexcept>

namespace mcl::ros_glue {

namespace {

// camera_info holds K, R (3x3) and P (3x4) as row-major arrays: matrix -> array and array -> matrix.
template <class Derived, class Array>
void copy_matrix(const Eigen::MatrixBase<Derived>& m, Array& a) {
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) a[r * m.cols() + c] = m(r, c);
}

template <class Array, class Derived>
void copy_matrix(const Array& a, Eigen::MatrixBase<Derived>& m) {
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = a[r * m.cols() + c];
}

// CameraCalibration <-> CameraInfo, either way (width and height cast to the destination's integer type).
template <class To, class From>
void copy_camera_info_fields(To& to, const From& from) {
  to.width = static_cast<decltype(to.width)>(from.width);
  to.height = static_cast<decltype(to.height)>(from.height);
  to.distortion_model = from.distortion_model;
  to.D = from.D;
  copy_matrix(from.K, to.K);
  copy_matrix(from.R, to.R);
  copy_matrix(from.P, to.P);
}

// The fields an ObservationSet and the Observations message share by name, either way (the sizes
// cast to the destination's integer type).
template <class To, class From>
void copy_common_set_fields(To& to, const From& from) {
  to.camera_name = from.camera_name;
  to.image_width = static_cast<decltype(to.image_width)>(from.image_width);
  to.image_height = static_cast<decltype(to.image_height)>(from.image_height);
  to.detector = from.detector;
  to.board_cols = static_cast<decltype(to.board_cols)>(from.board_cols);
  to.board_rows = static_cast<decltype(to.board_rows)>(from.board_rows);
}

// The same for an Observation and the Observation message.
template <class To, class From>
void copy_common_observation_fields(To& to, const From& from) {
  to.label = from.label;
  to.class_name = from.class_name;
  to.score = from.score;
  to.area_px2 = from.area_px2;
  to.exposure_offset_s = from.exposure_offset_s;
}

}  // namespace

sensor_msgs::CameraInfo to_camera_info_msg(const camera::CameraCalibration& calib) {
  sensor_msgs::CameraInfo msg;
  copy_camera_info_fields(msg, calib);
  return msg;
}

camera::CameraCalibration camera_info_fields(const sensor_msgs::CameraInfo& msg) {
  camera::CameraCalibration calib;
  copy_camera_info_fields(calib, msg);
  return calib;
}

camera::CameraCalibration from_camera_info_msg(const sensor_msgs::CameraInfo& msg) {
  camera::CameraCalibration calib;
  copy_camera_info_fields(calib, msg);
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

geometry_msgs::TransformStamped to_transform_stamped_msg(const geometry_msgs::Transform& T, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform = T;
  return t;
}

geometry_msgs::TransformStamped to_transform_stamped_msg(const geometry::Transform& T, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child) {
  return to_transform_stamped_msg(to_transform_msg(T), stamp, parent, child);
}

multicam_localization::Observations to_observations_msg(const detect::ObservationSet& set) {
  multicam_localization::Observations msg;
  msg.header.stamp.fromSec(set.stamp_s);
  msg.header.frame_id = set.frame_id;
  copy_common_set_fields(msg, set);
  msg.observations.reserve(set.observations.size());
  for (const auto& o : set.observations) {
    multicam_localization::Observation m;
    copy_common_observation_fields(m, o);
    m.x_px = o.pixel.x();
    m.y_px = o.pixel.y();
    m.covariance_px2 = {o.covariance_px2(0, 0), o.covariance_px2(0, 1), o.covariance_px2(1, 0), o.covariance_px2(1, 1)};
    m.corners_px.reserve(2 * o.corners.size());
    for (const auto& c : o.corners) {
      m.corners_px.push_back(c.x());
      m.corners_px.push_back(c.y());
    }
    msg.observations.push_back(std::move(m));
  }
  return msg;
}

detect::ObservationSet from_observations_msg(const multicam_localization::Observations& msg) {
  detect::ObservationSet set;
  set.stamp_s = msg.header.stamp.toSec();
  set.frame_id = msg.header.frame_id;
  copy_common_set_fields(set, msg);
  set.observations.reserve(msg.observations.size());
  for (const auto& m : msg.observations) {
    detect::Observation o;
    copy_common_observation_fields(o, m);
    o.pixel = {m.x_px, m.y_px};
    o.covariance_px2 << m.covariance_px2[0], m.covariance_px2[1], m.covariance_px2[2], m.covariance_px2[3];
    for (size_t i = 0; i + 1 < m.corners_px.size(); i += 2)
      o.corners.emplace_back(m.corners_px[i], m.corners_px[i + 1]);
    set.observations.push_back(std::move(o));
  }
  return set;
}

}  // namespace mcl::ros_glue
