#include "multicam_localization/motion/pose_request.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <sstream>

namespace mcl::motion {

namespace {
std::string num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}
}  // namespace

std::string check_pose_request(const PoseRequest& r, double now_s, const PoseRequestLimits& limits) {
  const double position[3] = {r.x_m, r.y_m, r.z_m};
  const char* position_names[3] = {"position.x", "position.y", "position.z"};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(position[i])) return std::string(position_names[i]) + " is not finite";
  }
  for (int i = 0; i < 2; ++i) {
    if (std::abs(position[i]) > limits.max_abs_xy_m) {
      return std::string(position_names[i]) + " = " + num(position[i]) +
             " m is beyond the map (|x|, |y| <= " + num(limits.max_abs_xy_m) + " m)";
    }
  }
  const double q[4] = {r.qx, r.qy, r.qz, r.qw};
  for (double v : q) {
    if (!std::isfinite(v)) return "orientation is not finite";
  }
  const double norm = std::sqrt(r.qx * r.qx + r.qy * r.qy + r.qz * r.qz + r.qw * r.qw);
  if (std::abs(norm - 1.0) > limits.quaternion_norm_tolerance) {
    return "orientation quaternion has norm " + num(norm) +
           ": it must be a unit quaternion (yaw only: z = sin(yaw/2), w = cos(yaw/2))";
  }
  Eigen::Matrix<double, 6, 6> c;
  for (int i = 0; i < 36; ++i) {
    if (!std::isfinite(r.covariance[i])) return "covariance[" + std::to_string(i) + "] is not finite";
    c(i / 6, i % 6) = r.covariance[i];
  }
  const double scale = std::max(1.0, c.cwiseAbs().maxCoeff());
  if (!((c - c.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale)) return "covariance is not symmetric";
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(c, Eigen::EigenvaluesOnly);
  if (eig.eigenvalues().minCoeff() < -1e-9 * scale) {
    return "covariance is not positive semi-definite (smallest eigenvalue " + num(eig.eigenvalues().minCoeff()) + ")";
  }
  if (!(c(0, 0) > 0) || !(c(1, 1) > 0) || !(c(5, 5) > 0)) {
    return "covariance needs positive variances of x, y and yaw (covariance[0], [7], [35])";
  }
  if (r.has_stamp) {
    if (!std::isfinite(r.stamp_s)) return "header.stamp is not finite";
    if (std::abs(r.stamp_s - now_s) > limits.max_stamp_offset_s) {
      return "header.stamp is " + num(r.stamp_s - now_s) + " s from now (more than " + num(limits.max_stamp_offset_s) +
             " s): use a zero stamp for 'now'";
    }
  }
  return "";
}

}  // namespace mcl::motion
