// Joint refinement of several cameras (Ceres): every camera's pose, optionally its intrinsics, and
// the positions of shared target points, in one bundle adjustment with a robust loss.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mcl::calib {

struct BaCamera {
  std::string name;
  camera::CameraCalibration calibration;  // pinhole (plumb_bob / rational_polynomial / none)
  geometry::Transform T_camera_map = geometry::Transform::Identity();  // initial guess (e.g. from PnP)
};
struct BaPoint {
  Eigen::Vector3d position_map = Eigen::Vector3d::Zero();  // known (fixed) or initial guess
  bool fixed = true;  // surveyed reference points are fixed; shared targets (tags, board corners) free
};
struct BaObservation {
  int camera = 0;
  int point = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  double sigma_px = 1.0;  // image noise of this observation: residuals are weighted by 1 / sigma^2
};
struct BaOptions {
  bool refine_intrinsics = false;  // fx, fy, cx, cy, k1, k2 of every camera
  double huber_px = 1.0;           // robust loss scale (px, whatever the sigmas); 0 = plain least squares
  int max_iterations = 100;
};
struct BaResult {
  std::vector<BaCamera> cameras;            // refined
  std::vector<Eigen::Vector3d> points_map;  // refined (fixed ones unchanged)
  std::vector<double> camera_rms_px;        // per camera, after
  std::vector<double> camera_rms_before_px;
  double rms_px = 0.0;
  int iterations = 0;
  std::string report;  // Ceres' brief report
};

// Throws std::invalid_argument when the problem is not determined: an index out of range, a camera
// with fewer than 4 observations, no fixed point (free gauge), a free point seen by fewer than 2
// cameras.
BaResult refine_jointly(const std::vector<BaCamera>& cameras, const std::vector<BaPoint>& points,
                        const std::vector<BaObservation>& observations, const BaOptions& options = {});

}  // namespace mcl::calib
