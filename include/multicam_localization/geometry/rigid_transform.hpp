// Rigid transforms on Eigen. Naming: T_a_b maps points expressed in frame b into frame a
// (p_a = T_a_b * p_b), so T_a_c = T_a_b * T_b_c. This matches tf2's lookupTransform(a, b).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mcl::geometry {

using Transform = Eigen::Isometry3d;

/// The rigid transform with rotation R and translation t: p_a = R * p_b + t.
Transform make_transform(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
/// T_a_c = T_a_b * T_b_c.
Transform compose(const Transform& T_a_b, const Transform& T_b_c);
// Exact inverse of a rigid transform: [R^T | -R^T t].
Transform invert(const Transform& T_a_b);

// Rotation of `angle_rad` about the unit axis `axis` (normalized here; must be non-zero).
Eigen::Matrix3d rotation_from_angle_axis(const Eigen::Vector3d& axis, double angle_rad);
// Angle in [0, pi] and unit axis; axis is (1, 0, 0) for the identity.
void angle_axis_from_rotation(const Eigen::Matrix3d& R, Eigen::Vector3d& axis, double& angle_rad);

// Rodrigues vector (axis * angle), as cv::Rodrigues uses it.
Eigen::Matrix3d rotation_from_rodrigues(const Eigen::Vector3d& rvec);
Eigen::Vector3d rodrigues_from_rotation(const Eigen::Matrix3d& R);

/// Rotations by angle_rad about the x, y and z axes (right-handed).
Eigen::Matrix3d rotation_x(double angle_rad);
Eigen::Matrix3d rotation_y(double angle_rad);
Eigen::Matrix3d rotation_z(double angle_rad);
/// The cross-product matrix: skew(v) * w = v x w.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

// Pose T_map_optical of a camera at `eye` looking at `target` (optical frame: z forward, x right,
// y down; `up` is the world's up, the image's -y). Throws std::invalid_argument when eye == target or
// the view direction is parallel to up.
Transform look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                  const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

// Angle of the rotation R_a^T R_b, in radians (geodesic distance on SO(3)).
double rotation_angle_between(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b);
// Nearest rotation matrix (SVD projection), for matrices that drifted from orthonormality.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M);

}  // namespace mcl::geometry
