#include "multicam_localization/detect/image_centre.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

namespace mcl::detect {

namespace {
// Centre of the ellipse x^T C x = 0 (homogeneous x = (u, v, 1)): the point where the gradient's
// first two components vanish, C[0:2,0:2] p = -C[0:2,2].
Eigen::Vector2d conic_centre(const Eigen::Matrix3d& C) {
  const Eigen::Matrix2d A = C.topLeftCorner<2, 2>();
  if (!(A.determinant() > 0))
    throw std::invalid_argument("image conic is not an ellipse");
  return A.partialPivLu().solve(Eigen::Vector2d(-C.topRightCorner<2, 1>()));
}
}  // namespace

Eigen::Vector2d sphere_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& c, double r) {
  if (!(r > 0)) throw std::invalid_argument("sphere_image_centre: radius must be > 0");
  if (c.norm() <= r) throw std::invalid_argument("sphere_image_centre: the camera is inside the sphere");
  if (c.z() <= r) throw std::invalid_argument("sphere_image_centre: the sphere is not entirely in front of the camera");
  // Rays v tangent to the sphere: (v . c)^2 = |v|^2 (|c|^2 - r^2), a cone; through x = K v.
  const Eigen::Matrix3d cone = c * c.transpose() - (c.squaredNorm() - r * r) * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Kinv = K.inverse();
  return conic_centre(Kinv.transpose() * cone * Kinv);
}

Eigen::Vector2d circle_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                                    double r) {
  if (!(r > 0)) throw std::invalid_argument("circle_image_centre: radius must be > 0");
  const Eigen::Vector3d normal = n.normalized();
  // In-plane axes e1, e2; plane point c + a e1 + b e2; homography (a, b, 1) -> image.
  Eigen::Vector3d e1 = normal.unitOrthogonal();
  Eigen::Vector3d e2 = normal.cross(e1);
  const double sin_rim = std::sqrt(std::max(0.0, 1.0 - std::pow(normal.z(), 2)));
  if (c.z() - r * sin_rim <= 0) throw std::invalid_argument("circle_image_centre: the circle is not in front of the camera");
  if (std::abs(normal.dot(c.normalized())) < 1e-9) throw std::invalid_argument("circle_image_centre: circle seen edge-on");
  Eigen::Matrix3d H;
  H.col(0) = e1;
  H.col(1) = e2;
  H.col(2) = c;
  H = K * H;
  const Eigen::Matrix3d Q = Eigen::Vector3d(1, 1, -r * r).asDiagonal();
  const Eigen::Matrix3d Hinv = H.inverse();
  return conic_centre(Hinv.transpose() * Q * Hinv);
}

}  // namespace mcl::detect
