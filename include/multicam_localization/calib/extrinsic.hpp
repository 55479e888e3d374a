// Camera pose from known 3D-2D correspondences (seed 001 section 3.3): a closed-form start (SQPnP,
// EPnP, or IPPE for planar targets), Levenberg-Marquardt refinement, an optional RANSAC, the
// reprojection RMS and the 6x6 pose covariance from the Jacobian, and the camera centre (eq. 12).
#pragma once

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mcl::calib {

enum class PnpMethod { kAuto, kSqpnp, kEpnp, kIppe, kIterative };
// "auto", "sqpnp", "epnp", "ippe", "iterative". Throws std::invalid_argument otherwise.
PnpMethod pnp_method_from_name(const std::string& name);

struct PnpOptions {
  PnpMethod method = PnpMethod::kAuto;  // Auto: IPPE when the points are coplanar, else SQPnP
  bool refine_lm = true;                // cv::solvePnPRefineLM on the (inlier) points
  bool ransac = false;                  // cv::solvePnPRansac (EPnP minimal sets) before the start
  double ransac_threshold_px = 4.0;
  double ransac_confidence = 0.999;
  int ransac_iterations = 500;
};

struct PnpResult {
  geometry::Transform T_camera_map = geometry::Transform::Identity();  // p_camera = T_camera_map * p_map
  double rms_px = 0.0;                                                 // over the inliers
  std::vector<double> residuals_px;                                    // every input point
  std::vector<int> inliers;                                            // indices of the points used in the final fit
  // Covariance of [rvec (Rodrigues, rad), tvec (m)] of T_camera_map: sigma^2 (J^T J)^-1 with
  // sigma^2 = SSR / (2N - 6) (the residuals' own scale).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // Covariance of the camera centre in map (m^2), propagated from `covariance`.
  Eigen::Matrix3d centre_covariance = Eigen::Matrix3d::Zero();
  // Covariance in the camera rig's order (geometry/triangulation.hpp): camera centre x y z in map
  // (m), then a small rotation of the camera about its centre in map axes (rad).
  Eigen::Matrix<double, 6, 6> map_pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::string method;  // what produced the start ("sqpnp", "ippe", ...)

  /// The inverse pose: p_map = T_map_camera * p_camera.
  geometry::Transform T_map_camera() const { return geometry::invert(T_camera_map); }
  // Seed 001 eq. 12: C = -R^T t.
  Eigen::Vector3d camera_centre() const;
};

// Needs >= 4 finite points not all collinear. Throws std::invalid_argument for bad input (with
// what to do) and std::runtime_error when no pose is found. `calib` must be pinhole
// (plumb_bob / rational_polynomial / none).
// `pixel_sigmas_px` (empty = all equal): each point's image noise (px, > 0), for mixing targets of
// different precision (colour-blob centroids ~1 px, checkerboard and tag corners ~0.2 px in a
// quality-10 JPEG). The closed-form start is unweighted; the final refinement minimises
// sum |r_i|^2 / sigma_i^2 (Gauss-Newton with Levenberg damping) and the covariance is
// s^2 (J^T W J)^-1 with s^2 = sum w r^2 / (2N - 6). rms_px stays the plain RMS over the inliers.
PnpResult solve_pnp(const std::vector<Eigen::Vector3d>& points_map, const std::vector<Eigen::Vector2d>& pixels,
                    const camera::CameraCalibration& calib, const PnpOptions& options = {},
                    const std::vector<double>& pixel_sigmas_px = {});

// Reprojection residual norms (px) of the points under a pose; NaN for points behind the camera.
std::vector<double> reprojection_errors(const std::vector<Eigen::Vector3d>& points_map,
                                        const std::vector<Eigen::Vector2d>& pixels,
                                        const camera::CameraCalibration& calib,
                                        const geometry::Transform& T_camera_map);

}  // namespace mcl::calib
