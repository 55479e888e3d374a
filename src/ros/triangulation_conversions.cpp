#include "multicam_localization/ros/triangulation_conversions.hpp"

namespace mcl::ros_glue {

geometry_msgs::PointStamped to_point_msg(const Eigen::Vector3d& p, const ros::Time& stamp,
                                         const std::string& frame_id) {
  geometry_msgs::PointStamped msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.point.x = p.x();
  msg.point.y = p.y();
  msg.point.z = p.z();
  return msg;
}

geometry_msgs::PoseWithCovarianceStamped to_position_pose_msg(const Eigen::Vector3d& p,
                                                              const Eigen::Matrix3d& covariance_m2,
                                                              const ros::Time& stamp, const std::string& frame_id,
                                                              double fixed_height_variance_m2) {
  geometry_msgs::PoseWithCovarianceStamped msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.pose.pose.position.x = p.x();
  msg.pose.pose.position.y = p.y();
  msg.pose.pose.position.z = p.z();
  msg.pose.pose.orientation.w = 1.0;
  Eigen::Matrix3d C = covariance_m2;
  if (C(2, 2) <= 0) C(2, 2) = fixed_height_variance_m2;
  // Row-major 6x6 over (x, y, z, rot x, rot y, rot z).
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) msg.pose.covariance[r * 6 + c] = C(r, c);
  for (int i = 3; i < 6; ++i) msg.pose.covariance[i * 6 + i] = kUnknownVariance;
  return msg;
}

}  // namespace mcl::ros_glue
