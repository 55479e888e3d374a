// Conversions between the motion core (Pose2D, covariances) and ROS messages (nav_msgs/Odometry,
// geometry_msgs/PoseWithCovarianceStamped, tf). Part of libmulticam_localization_ros.
#pragma once

#include "multicam_localization/motion/diff_drive_odometry.hpp"
#include "multicam_localization/motion/fusion_filter.hpp"
#include "multicam_localization/motion/pose_request.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/node_handle.h>
#include <ros/time.h>

#include <Eigen/Core>

#include <string>

namespace mcl::ros_glue {

// Planar pose from a 3D pose: x, y and the yaw of the quaternion (ZYX).
motion::Pose2D to_pose2d(const geometry_msgs::Pose& pose);
geometry_msgs::Pose to_pose_msg(const motion::Pose2D& pose);
// 3x3 (x, y, yaw) covariance <-> the 6x6 row-major (x, y, z, roll, pitch, yaw) of ROS.
void to_covariance6(const Eigen::Matrix3d& cov, boost::array<double, 36>& out);
Eigen::Matrix3d from_covariance6_xyyaw(const boost::array<double, 36>& in);

/// nav_msgs/Odometry of `pose` in `frame` (child_frame_id `child`) with pose_cov as to_covariance6 spreads it,
/// and the twist (v_mps forward, w_radps yaw rate) in the child frame with variances var_v and var_w.
nav_msgs::Odometry to_odometry_msg(const ros::Time& stamp, const std::string& frame, const std::string& child,
                                   const motion::Pose2D& pose, const Eigen::Matrix3d& pose_cov, double v_mps,
                                   double w_radps, double var_v, double var_w);
// The planar pose as tf carries it (z = 0), argument order as conversions.hpp's overloads.
geometry_msgs::TransformStamped to_transform_stamped_msg(const motion::Pose2D& pose, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child);

// Orientation variances at or above this (rad^2, about (3.2 rad)^2) mean "no heading" (the triangulator
// publishes 1e6 for position-only fixes).
constexpr double kMaxUsableYawVariance = 10.0;

// A position fix from the triangulator: the point and the 3x3 block of its covariance.
struct PositionFix {
  Eigen::Vector3d p_m;
  Eigen::Matrix3d cov_m2;
  // Yaw and its variance when the message carries a usable orientation (variance > 0 and finite).
  bool has_yaw = false;
  double yaw_rad = 0.0;
  double yaw_var_rad2 = 0.0;
};
/// The fix a triangulator's message carries; has_yaw when its yaw variance is in (0, kMaxUsableYawVariance)
/// and its quaternion is not zero.
PositionFix from_pose_fix_msg(const geometry_msgs::PoseWithCovarianceStamped& msg);

// The localizer's filter settings: each of ~history_length_s, ~mahalanobis_threshold,
// ~time_jump_tolerance_s, ~accel_noise_mps2, ~angular_accel_noise_radps2, ~initial_yaw_rad,
// ~initial_yaw_std_rad, ~min_height_variance_m2, ~yaw_from_motion_baseline_m and
// ~reinitialize_after_rejections that is set replaces the value in config. Throws
// std::invalid_argument naming a parameter that is not a number or outside its range.
void read_fusion_params(const ros::NodeHandle& pnh, motion::FusionParams& config);

// A set_pose / initialpose message as the core checks it (motion::check_pose_request).
motion::PoseRequest to_pose_request(const geometry_msgs::PoseWithCovarianceStamped& msg);

}  // namespace mcl::ros_glue
