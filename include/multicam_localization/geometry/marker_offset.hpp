// The robot's base from a fix of the marker it carries (the triangulator's base_pose).
#pragma once

#include <Eigen/Core>

namespace mcl::geometry {

struct PositionWithCovariance {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
};

// The base is below the marker: with the robot upright, base = marker - t_base_marker rotated by
// the unknown yaw. The vertical part is exact; a horizontal offset r adds r^2/2 variance per axis
// (uniform yaw) to x and y. The position is the marker's lowered by t_base_marker.z().
PositionWithCovariance base_below_marker(const Eigen::Vector3d& marker_map, const Eigen::Matrix3d& covariance_m2,
                                         const Eigen::Vector3d& t_base_marker);

}  // namespace mcl::geometry
