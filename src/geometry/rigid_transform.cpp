#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::geometry {

Transform make_transform(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Transform T = Transform::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Transform compose(const Transform& T_a_b, const Transform& T_b_c) { return T_a_b * T_b_c; }

Transform invert(const Transform& T_a_b) {
  const Eigen::Matrix3d Rt = T_a_b.linear().transpose();
  return make_transform(Rt, -Rt * T_a_b.translation());
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d rotation_from_angle_axis(const Eigen::Vector3d& axis, double angle_rad) {
  const double n = axis.norm();
  if (!(n > 0) || !std::isfinite(n)) throw std::invalid_argument("rotation axis must be a non-zero finite vector");
  return Eigen::AngleAxisd(angle_rad, axis / n).toRotationMatrix();
}

void angle_axis_from_rotation(const Eigen::Matrix3d& R, Eigen::Vector3d& axis, double& angle_rad) {
  const Eigen::AngleAxisd aa(nearest_rotation(R));
  angle_rad = aa.angle();
  axis = aa.axis();
  if (angle_rad < 0) {
    angle_rad = -angle_rad;
    axis = -axis;
  }
  if (angle_rad == 0.0) axis = Eigen::Vector3d::UnitX();
}

Eigen::Matrix3d rotation_from_rodrigues(const Eigen::Vector3d& rvec) {
  const double angle = rvec.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

Eigen::Vector3d rodrigues_from_rotation(const Eigen::Matrix3d& R) {
  Eigen::Vector3d axis;
  double angle = 0;
  angle_axis_from_rotation(R, axis, angle);
  return axis * angle;
}

Eigen::Matrix3d rotation_x(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d rotation_y(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rotation_z(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

double rotation_angle_between(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  const Eigen::Matrix3d D = R_a.transpose() * R_b;
  // atan2 of the skew part's norm and the trace is accurate near 0 and pi, unlike acos alone.
  const Eigen::Vector3d w(D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1));
  return std::atan2(0.5 * w.norm(), 0.5 * (D.trace() - 1.0));
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Transform look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = target - eye;
  if (!(forward.norm() > 0))
    throw std::invalid_argument("look_at: eye and target coincide; place the camera away from the target");
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x_raw = z.cross(up);
  if (!(x_raw.norm() > 1e-9 * up.norm()))
    throw std::invalid_argument("look_at: view direction is parallel to up; pass a different up vector");
  const Eigen::Vector3d x = x_raw.normalized();
  const Eigen::Vector3d y = z.cross(x);  // image down
  Eigen::Matrix3d R;
  R << x, y, z;
  return make_transform(R, eye);
}

}  // namespace mcl::geometry
