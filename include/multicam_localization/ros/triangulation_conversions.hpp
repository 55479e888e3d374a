// Triangulation results as standard messages (REP-103/105: positions in the map frame).
#pragma once

#include "multicam_localization/geometry/triangulation.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>

#include <string>

namespace mcl::ros_glue {

/// p (m) as a PointStamped in frame_id at stamp.
geometry_msgs::PointStamped to_point_msg(const Eigen::Vector3d& p, const ros::Time& stamp, const std::string& frame_id);
// covariance_m2 goes into the position block; a zero z variance (fixed height) is replaced by
// fixed_height_variance_m2 so the matrix stays positive definite for consumers that invert it. The
// orientation is unknown: identity quaternion, rotation variances kUnknownVariance (consumers that
// fuse poses must ignore it).
geometry_msgs::PoseWithCovarianceStamped to_position_pose_msg(const Eigen::Vector3d& p,
                                                              const Eigen::Matrix3d& covariance_m2,
                                                              const ros::Time& stamp, const std::string& frame_id,
                                                              double fixed_height_variance_m2);

}  // namespace mcl::ros_glue
