// Pinhole camera with OpenCV's distortion model (plumb_bob k1 k2 p1 p2 k3, rational_polynomial
// k1 k2 p1 p2 k3 k4 k5 k6). Conventions follow OpenCV and sensor_msgs/CameraInfo: the camera frame
// is optical (z forward, x right, y down), pixels have their origin at the centre of the top-left
// pixel.
#pragma once

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace mcl::camera {

enum class DistortionModel { kNone, kPlumbBob, kRationalPolynomial };

// "plumb_bob", "rational_polynomial" or "none"/"" (ROS names). Throws std::invalid_argument otherwise.
DistortionModel distortion_model_from_name(const std::string& name);
std::string name_of(DistortionModel model);

// Distortion coefficients in OpenCV order: k1 k2 p1 p2 k3 k4 k5 k6 (absent ones are zero).
struct Distortion {
  DistortionModel model = DistortionModel::kNone;
  std::array<double, 8> coeffs{};  // k1 k2 p1 p2 k3 k4 k5 k6

  // From an OpenCV/ROS coefficient vector of length 0, 4, 5 or 8. Throws std::invalid_argument.
  static Distortion from_vector(const std::vector<double>& d);
  static Distortion from_vector(DistortionModel model, const std::vector<double>& d);
  // Length 5 for plumb_bob, 8 for rational_polynomial, 0 for none.
  std::vector<double> to_vector() const;
  bool is_zero() const;
};

class PinholeCamera {
 public:
  /// Identity K, no distortion, a 0 x 0 image.
  PinholeCamera() = default;
  /// K in pixels, image size width x height in pixels.
  /// @throws std::invalid_argument when K is not [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0 and finite entries,
  /// or when width or height is negative.
  PinholeCamera(const Eigen::Matrix3d& K, const Distortion& distortion, int width, int height);

  /// The camera matrix (pixels).
  const Eigen::Matrix3d& K() const { return K_; }
  /// The distortion model and coefficients.
  const Distortion& distortion() const { return distortion_; }
  /// Image size in pixels.
  int width() const { return width_; }
  int height() const { return height_; }
  /// Focal lengths and principal point from K, in pixels.
  double fx() const { return K_(0, 0); }
  double fy() const { return K_(1, 1); }
  double cx() const { return K_(0, 2); }
  double cy() const { return K_(1, 2); }

  // Normalized undistorted coordinates (x/z, y/z) -> normalized distorted coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& xy) const;
  // d distort / d xy at xy.
  Eigen::Matrix2d distort_jacobian(const Eigen::Vector2d& xy) const;
  // Inverse of distort by Gauss-Newton, converged to ~1e-15; nullopt if it does not converge
  // (a point outside the region where the model is invertible).
  std::optional<Eigen::Vector2d> undistort_normalized(const Eigen::Vector2d& xy_distorted) const;

  // Point in the camera frame -> pixel (with distortion). nullopt if the point is not in front (z <= 0).
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_camera) const;
  // d pixel / d p_camera (2x3), at a point in front of the camera.
  Eigen::Matrix<double, 2, 3> project_jacobian(const Eigen::Vector3d& p_camera) const;
  // Pixel -> undistorted normalized coordinates (x/z, y/z), like cv::undistortPoints without R/P.
  std::optional<Eigen::Vector2d> undistort_pixel(const Eigen::Vector2d& pixel) const;
  // Pixel -> unit ray in the camera frame.
  std::optional<Eigen::Vector3d> unproject(const Eigen::Vector2d& pixel) const;

  /// Whether pixel lies in the image shrunk by margin_px on each side; pixel centres are at integer
  /// coordinates, so the whole image is [-0.5, width - 0.5] x [-0.5, height - 0.5] (bounds included).
  bool in_image(const Eigen::Vector2d& pixel, double margin_px = 0.0) const;

 private:
  Eigen::Matrix3d K_ = Eigen::Matrix3d::Identity();
  Distortion distortion_;
  int width_ = 0;
  int height_ = 0;
};

}  // namespace mcl::camera
