// Conversions between the ROS-free core types and ROS messages. Only nodes, nodelets and tests
// include this (it is part of libmulticam_localization_ros, never of the core).
#pragma once

#include "multicam_localization/Observations.h"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <geometry_msgs/Transform.h>
#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>

namespace mcl::ros_glue {

// Variance published for a component the estimate does not give (a planar pose's z, roll and pitch;
// a position-only fix's orientation): the usual "not measured" value, which consumers such as
// robot_localization ignore.
constexpr double kUnknownVariance = 1e6;

/// The calibration's fields as a CameraInfo (header left empty).
sensor_msgs::CameraInfo to_camera_info_msg(const camera::CameraCalibration& calib);
// Throws std::runtime_error with the reason when the message is not a usable calibration.
camera::CameraCalibration from_camera_info_msg(const sensor_msgs::CameraInfo& msg);
// The fields alone, unchecked (for callers that check them with their own rules).
camera::CameraCalibration camera_info_fields(const sensor_msgs::CameraInfo& msg);

/// geometry::Transform <-> geometry_msgs::Transform (from_transform_msg normalizes the quaternion).
geometry_msgs::Transform to_transform_msg(const geometry::Transform& T);
geometry::Transform from_transform_msg(const geometry_msgs::Transform& msg);
// parent -> child as tf carries it: T is the child frame's pose in the parent frame. Every
// TransformStamped the package publishes is built by one of these overloads (same argument order;
// motion_conversions.hpp adds the one for a planar motion::Pose2D).
geometry_msgs::TransformStamped to_transform_stamped_msg(const geometry_msgs::Transform& T, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child);
geometry_msgs::TransformStamped to_transform_stamped_msg(const geometry::Transform& T, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child);

/// The set as an Observations message: header from stamp_s and frame_id, then every observation.
multicam_localization::Observations to_observations_msg(const detect::ObservationSet& set);
// stamp_s is header.stamp in seconds.
detect::ObservationSet from_observations_msg(const multicam_localization::Observations& msg);

}  // namespace mcl::ros_glue
