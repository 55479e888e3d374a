#include "multicam_localization/camera/pinhole_camera.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

namespace mcl::camera {

DistortionModel distortion_model_from_name(const std::string& name) {
  if (name.empty() || name == "none") return DistortionModel::kNone;
  if (name == "plumb_bob") return DistortionModel::kPlumbBob;
  if (name == "rational_polynomial") return DistortionModel::kRationalPolynomial;
  throw std::invalid_argument("unsupported distortion_model '" + name +
                              "': use plumb_bob (k1 k2 p1 p2 k3) or rational_polynomial (k1..k6, p1, p2)");
}

std::string name_of(DistortionModel model) {
  switch (model) {
    case DistortionModel::kPlumbBob:
      return "plumb_bob";
    case DistortionModel::kRationalPolynomial:
      return "rational_polynomial";
    case DistortionModel::kNone:
      break;
  }
  return "none";
}

Distortion Distortion::from_vector(const std::vector<double>& d) {
  switch (d.size()) {
    case 0:
      return from_vector(DistortionModel::kNone, d);
    case 4:
    case 5:
      return from_vector(DistortionModel::kPlumbBob, d);
    case 8:
      return from_vector(DistortionModel::kRationalPolynomial, d);
    default:
      throw std::invalid_argument("distortion vector has " + std::to_string(d.size()) +
                                  " coefficients: expected 0, 4, 5 (plumb_bob) or 8 (rational_polynomial)");
  }
}

Distortion Distortion::from_vector(DistortionModel model, const std::vector<double>& d) {
  Distortion out;
  out.model = model;
  const size_t max_size = model == DistortionModel::kRationalPolynomial ? 8
                          : model == DistortionModel::kPlumbBob         ? 5
                                                                        : 0;
  if (d.size() > max_size) {
    // ROS writes a zero-length D for "none"; tolerate extra all-zero entries, reject real ones.
    for (size_t i = max_size; i < d.size(); ++i) {
      if (d[i] != 0.0) {
        throw std::invalid_argument("distortion model " + name_of(model) + " takes " + std::to_string(max_size) +
                                    " coefficients, got " + std::to_string(d.size()));
      }
    }
  }
  for (size_t i = 0; i < std::min(d.size(), max_size); ++i) {
    if (!std::isfinite(d[i]))
      throw std::invalid_argument("distortion coefficient " + std::to_string(i) + " is not finite");
    out.coeffs[i] = d[i];
  }
  return out;
}

std::vector<double> Distortion::to_vector() const {
  switch (model) {
    case DistortionModel::kPlumbBob:
      return {coeffs.begin(), coeffs.begin() + 5};
    case DistortionModel::kRationalPolynomial:
      return {coeffs.begin(), coeffs.end()};
    case DistortionModel::kNone:
      break;
  }
  return {};
}

bool Distortion::is_zero() const {
  for (double c : coeffs) {
    if (c != 0.0) return false;
  }
  return true;
}

PinholeCamera::PinholeCamera(const Eigen::Matrix3d& K, const Distortion& distortion, int width, int height)
    : K_(K), distortion_(distortion), width_(width), height_(height) {
  if (!K.allFinite() || K(0, 0) <= 0 || K(1, 1) <= 0 || K(2, 2) != 1.0 || K(1, 0) != 0 || K(2, 0) != 0 ||
      K(2, 1) != 0) {
    throw std::invalid_argument("camera matrix must be [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0 and finite entries");
  }
  if (width < 0 || height < 0) throw std::invalid_argument("image size must not be negative");
}

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& xy) const {
  const auto& c = distortion_.coeffs;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + c[0] * r2 + c[1] * r4 + c[4] * r6) / (1 + c[5] * r2 + c[6] * r4 + c[7] * r6);
  return {x * radial + 2 * c[2] * x * y + c[3] * (r2 + 2 * x * x),
          y * radial + c[2] * (r2 + 2 * y * y) + 2 * c[3] * x * y};
}

Eigen::Matrix2d PinholeCamera::distort_jacobian(const Eigen::Vector2d& xy) const {
  const auto& c = distortion_.coeffs;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double num = 1 + c[0] * r2 + c[1] * r4 + c[4] * r6;
  const double den = 1 + c[5] * r2 + c[6] * r4 + c[7] * r6;
  const double dnum_dr2 = c[0] + 2 * c[1] * r2 + 3 * c[4] * r4;
  const double dden_dr2 = c[5] + 2 * c[6] * r2 + 3 * c[7] * r4;
  const double radial = num / den;
  const double dradial_dr2 = (dnum_dr2 * den - num * dden_dr2) / (den * den);
  // dr2/dx = 2x, dr2/dy = 2y
  Eigen::Matrix2d J;
  J(0, 0) = radial + x * dradial_dr2 * 2 * x + 2 * c[2] * y + c[3] * (2 * x + 4 * x);
  J(0, 1) = x * dradial_dr2 * 2 * y + 2 * c[2] * x + c[3] * 2 * y;
  J(1, 0) = y * dradial_dr2 * 2 * x + c[2] * 2 * x + 2 * c[3] * y;
  J(1, 1) = radial + y * dradial_dr2 * 2 * y + c[2] * (2 * y + 4 * y) + 2 * c[3] * x;
  return J;
}

std::optional<Eigen::Vector2d> PinholeCamera::undistort_normalized(const Eigen::Vector2d& xy_distorted) const {
  if (!xy_distorted.allFinite()) return std::nullopt;
  if (distortion_.is_zero()) return xy_distorted;
  // Gauss-Newton on distort(xy) = xy_distorted, started at the distorted point. Converges
  // quadratically inside the invertible region; cv::undistortPoints' fixed-point iteration
  // (5 steps by default) is a cruder version of the same.
  Eigen::Vector2d xy = xy_distorted;
  for (int iter = 0; iter < 50; ++iter) {
    const Eigen::Vector2d residual = distort(xy) - xy_distorted;
    if (residual.norm() < 1e-16) return xy;
    const Eigen::Matrix2d J = distort_jacobian(xy);
    const double det = J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return std::nullopt;
    xy -= J.inverse() * residual;
    if (!xy.allFinite()) return std::nullopt;
  }
  if ((distort(xy) - xy_distorted).norm() < 1e-12) return xy;
  return std::nullopt;
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p_camera) const {
  if (!(p_camera.z() > 0) || !p_camera.allFinite()) return std::nullopt;
  const Eigen::Vector2d xy_d = distort(p_camera.head<2>() / p_camera.z());
  return Eigen::Vector2d(K_(0, 0) * xy_d.x() + K_(0, 1) * xy_d.y() + K_(0, 2), K_(1, 1) * xy_d.y() + K_(1, 2));
}

Eigen::Matrix<double, 2, 3> PinholeCamera::project_jacobian(const Eigen::Vector3d& p_camera) const {
  const double z = p_camera.z();
  const Eigen::Vector2d xy = p_camera.head<2>() / z;
  Eigen::Matrix<double, 2, 3> dxy_dp;
  dxy_dp << 1 / z, 0, -xy.x() / z, 0, 1 / z, -xy.y() / z;
  Eigen::Matrix2d Kxy;
  Kxy << K_(0, 0), K_(0, 1), 0, K_(1, 1);
  return Kxy * distort_jacobian(xy) * dxy_dp;
}

std::optional<Eigen::Vector2d> PinholeCamera::undistort_pixel(const Eigen::Vector2d& pixel) const {
  const double yd = (pixel.y() - K_(1, 2)) / K_(1, 1);
  const double xd = (pixel.x() - K_(0, 2) - K_(0, 1) * yd) / K_(0, 0);
  return undistort_normalized({xd, yd});
}

std::optional<Eigen::Vector3d> PinholeCamera::unproject(const Eigen::Vector2d& pixel) const {
  const auto xy = undistort_pixel(pixel);
  if (!xy) return std::nullopt;
  return Eigen::Vector3d(xy->x(), xy->y(), 1.0).normalized();
}

bool PinholeCamera::in_image(const Eigen::Vector2d& pixel, double margin_px) const {
  return pixel.x() >= -0.5 + margin_px && pixel.y() >= -0.5 + margin_px && pixel.x() <= width_ - 0.5 - margin_px &&
         pixel.y() <= height_ - 0.5 - margin_px;
}

}  // namespace mcl::camera
