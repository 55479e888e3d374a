// N-view triangulation of one point seen by several fixed, calibrated cameras, with the covariance
// the estimate really has, the Cramer-Rao bound of the rig, and a per-fix choice of which cameras
// to trust (seed 001 section 3.4-3.5: the source report found its error depended on the camera
// subset and had no criterion without ground truth; here the criterion is the predicted covariance
// from geometry and pixel noise, plus a chi-square gate and RANSAC over cameras for outliers).
//
// Conventions: T_map_camera maps points of the camera's optical frame into the map frame; pixels
// are raw (distorted) full-resolution pixels; covariances in px^2 and m^2. A camera's pose
// covariance (6x6) is in ROS's PoseWithCovariance order: [x y z] displacement of the camera centre
// in map axes (m), then [rx ry rz] small rotation of the camera about its centre in map axes (rad).
#pragma once

#include "multicam_localization/camera/pinhole_camera.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace mcl::geometry {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// A calibrated camera placed in the map.
struct CameraView {
  std::string name;
  camera::PinholeCamera camera;
  Transform T_map_camera = Transform::Identity();
  // Uncertainty of T_map_camera from the extrinsic calibration (see the order above); all zero = exact.
  Matrix6d pose_covariance = Matrix6d::Zero();
};

// One camera's pixel measurement of the target.
struct PixelObservation {
  int camera = 0;                                            // index into the CameraView list
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();           // raw (distorted) pixels
  Eigen::Matrix2d covariance_px2 = Eigen::Matrix2d::Zero();  // zero = unknown: options' default sigma
};

// How the cameras that pass the outlier tests are combined.
enum class SubsetPolicy {
  kAllWeighted,          // every inlier, weighted by its inverse covariance (minimum variance under the model)
  kBestPredictedPair,    // the inlier pair with the smallest predicted position variance (trace)
  kBestPredictedSubset,  // the inlier subset of at most max_cameras with the smallest predicted variance
};

struct TriangulationOptions {
  std::optional<double> fixed_height_m;  // set: solve x, y only with z = this value (map frame)
  // Set (and no fixed_height_m): the target is known to be at this height (map z, a robot on a flat
  // floor). A point farther than height_gate_m from it is another object of the target's colour (a
  // jacket, a bin): RANSAC and association skip such hypotheses, and a fix there fails.
  std::optional<double> expected_height_m;
  double height_gate_m = 0.15;
  double default_pixel_sigma_px = 0.5;  // used for observations whose covariance is zero
  int min_cameras = 2;                  // fewer inliers than this: no fix
  // Chi-square gate on each observation's whitened squared reprojection residual (2 dof);
  // 13.82 = 99.9 %. Observations beyond it are rejected as outliers.
  double gate_chi2 = 13.82;
  double max_reprojection_error_px = 20.0;  // hard cap on any used observation's residual norm
  bool ransac = true;                       // RANSAC over camera pairs when >= ransac_min_cameras see it
  int ransac_min_cameras = 4;
  bool use_pose_covariance = true;  // add each camera's pose uncertainty to its pixel covariance
  SubsetPolicy subset = SubsetPolicy::kAllWeighted;
  int max_cameras = 0;      // BestPredictedSubset: size limit (0 = no limit)
  int max_iterations = 15;  // Gauss-Newton / Levenberg-Marquardt iterations
};

struct TriangulationResult {
  bool ok = false;
  std::string error;  // when !ok: what was missing or wrong
  Eigen::Vector3d position_map = Eigen::Vector3d::Zero();
  // Predicted covariance of position_map (m^2). With a fixed height, the z row and column are zero.
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  std::vector<int> used_cameras;      // camera indices the estimate uses
  std::vector<int> rejected_cameras;  // cameras that saw the target but failed the gate / RANSAC
  std::vector<double> residuals_px;   // reprojection residual norm per used camera (same order)
  double chi2 = 0.0;                  // sum of whitened squared residuals of the used observations
  bool off_height = false;            // failed: the cameras agree on a point away from expected_height_m
  int iterations = 0;
};

// Homogeneous linear triangulation (Hartley-Zisserman 12.2) on undistorted normalized points, each
// row pair scaled to unit norm. nullopt when fewer than 2 observations undistort, or degenerate.
std::optional<Eigen::Vector3d> triangulate_dlt(const std::vector<CameraView>& views,
                                               const std::vector<PixelObservation>& observations);
// Same equations with z known: 2 unknowns, linear least squares (seed 001 eq. 19-20).
std::optional<Eigen::Vector3d> triangulate_dlt_fixed_height(const std::vector<CameraView>& views,
                                                            const std::vector<PixelObservation>& observations,
                                                            double height_m);

// Observation covariance used for weighting: the pixel covariance (or default sigma^2 I), plus the
// camera pose uncertainty propagated to the pixel at point_map when use_pose_covariance.
Eigen::Matrix2d effective_covariance_px2(const CameraView& view, const PixelObservation& observation,
                                         const Eigen::Vector3d& point_map, const TriangulationOptions& options);

// Fisher information of the point (3x3, or its x-y block when fixed height) from these observations.
Eigen::Matrix3d fisher_information(const std::vector<CameraView>& views,
                                   const std::vector<PixelObservation>& observations, const Eigen::Vector3d& point_map,
                                   const TriangulationOptions& options);
// Inverse of the Fisher information at point_map: the predicted covariance of a maximum-likelihood
// estimate there, and, evaluated at the true point, the Cramer-Rao bound. z row/column zero when
// fixed height. nullopt when the information is singular (e.g. one camera, or two collinear rays).
std::optional<Eigen::Matrix3d> predicted_covariance(const std::vector<CameraView>& views,
                                                    const std::vector<PixelObservation>& observations,
                                                    const Eigen::Vector3d& point_map,
                                                    const TriangulationOptions& options);
// The Cramer-Rao bound for a rig, a true point and isotropic pixel noise sigma_px on every camera
// that sees the point (in front, inside the image). nullopt when fewer than 2 cameras see it.
std::optional<Eigen::Matrix3d> cramer_rao_bound(const std::vector<CameraView>& views, const Eigen::Vector3d& point_map,
                                                double sigma_px, const TriangulationOptions& options = {});

// Maximum-likelihood refinement: minimizes sum r^T S^-1 r of the pixel residuals r (S = effective
// covariance) by Levenberg-Marquardt from `initial`. Fills position, covariance, residuals, chi2.
TriangulationResult refine_point(const std::vector<CameraView>& views,
                                 const std::vector<PixelObservation>& observations, const Eigen::Vector3d& initial,
                                 const TriangulationOptions& options);

// Whether point_map is within options.height_gate_m of options.expected_height_m (true when no
// height is expected, or the fix is solved at a fixed height).
bool at_expected_height(const TriangulationOptions& options, const Eigen::Vector3d& point_map);

// Whole fix: at most one observation per camera; RANSAC over camera pairs when enough cameras see
// the target, chi-square gate, refinement, subset policy. Never throws on data: !ok with a reason.
TriangulationResult triangulate(const std::vector<CameraView>& views, const std::vector<PixelObservation>& observations,
                                const TriangulationOptions& options = {});

// Association when a camera sees several candidate blobs of the target's class: candidates[c] are
// camera c's candidates (indices into views). Tries every pair of candidates from two cameras,
// triangulates, reprojects into the other cameras and takes the nearest candidate there within the
// gate; keeps the hypothesis with the most consistent cameras, then the lowest chi2. Returns the
// chosen observation per camera (cameras with no consistent candidate omitted); empty when no pair
// of candidates is mutually consistent.
std::vector<PixelObservation> associate(const std::vector<CameraView>& views,
                                        const std::vector<std::vector<PixelObservation>>& candidates,
                                        const TriangulationOptions& options = {});

// A sphere's image is (up to lens distortion) an ellipse whose centre is not the projection of the
// sphere's centre: off the optical axis it is pushed outwards. Returns pixel(ellipse centre) -
// pixel(projected centre) for a sphere of radius_m centred at centre_cam (camera frame); subtract
// it from a blob centroid to get the centre's projection. Zero when undefined (camera inside the
// sphere, or the sphere touching the plane z = 0).
Eigen::Vector2d sphere_centroid_offset_px(const camera::PinholeCamera& camera, const Eigen::Vector3d& centre_cam,
                                          double radius_m);

// The same for a flat circle (a printed disc: the reference points), centre and unit normal of its
// plane in the camera frame: its image ellipse's centre is pushed towards the circle's far side.
// Zero when undefined (seen edge-on, or not entirely in front of the camera).
Eigen::Vector2d circle_centroid_offset_px(const camera::PinholeCamera& camera, const Eigen::Vector3d& centre_cam,
                                          const Eigen::Vector3d& normal_cam, double radius_m);

}  // namespace mcl::geometry
