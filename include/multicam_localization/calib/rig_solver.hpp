// Rig calibration from a waved target (as Kalibr and MC-Calib do): every camera's intrinsics from
// its own views (unless given), the board pose of every view by PnP, a camera graph whose edges are
// board instants seen by both cameras, initial camera poses along its strongest spanning tree
// (most shared instants), then one bundle adjustment (Ceres, Huber loss) of every camera pose,
// every board pose and optionally the intrinsics, with outlier views removed. The reference frame
// is the first camera that is solved (the first listed when it is connected).
#pragma once

#include "multicam_localization/calib/rig_target.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

namespace mcl::calib {

struct RigCameraInput {
  std::string name;
  cv::Size image_size;
  std::optional<camera::CameraCalibration> intrinsics;  // given: used as the start (and kept unless refined)
};

// One camera's detection at one board instant (frames matched across cameras share an instant).
struct RigView {
  int camera = 0;
  int instant = 0;
  TargetView view;
};

struct RigSolveOptions {
  bool refine_intrinsics = false;  // fx fy cx cy k1 k2 p1 p2 k3 in the bundle adjustment
  double huber_px = 1.0;
  // A view whose RMS exceeds max(outlier_factor * median view RMS, outlier_min_rms_px) after a
  // bundle adjustment is removed and the adjustment rerun (at most max_rejection_rounds times).
  double outlier_factor = 4.0;
  double outlier_min_rms_px = 1.0;
  int max_rejection_rounds = 2;
  int min_corners = 8;           // fewer corners: the view is not used
  int max_intrinsic_views = 40;  // views spread over the sequence for cv::calibrateCamera
  int max_iterations = 100;
};

struct RigCameraResult {
  std::string name;
  bool solved = false;
  std::string error;                      // why not, when not solved
  camera::CameraCalibration calibration;  // given or estimated, refined when asked
  bool intrinsics_estimated = false;
  double intrinsic_rms_px = 0.0;                                       // cv::calibrateCamera's, when estimated
  geometry::Transform T_ref_camera = geometry::Transform::Identity();  // p_ref = T_ref_camera p_camera
  int views = 0;                                                       // views in the final adjustment
  int rejected_views = 0;
  double rms_px = 0.0;
  Eigen::Vector3d translation_sd_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rotation_sd_deg = Eigen::Vector3d::Zero();  // of the rotation vector, about ref x y z
};

struct RigViewResidual {
  int camera = 0;
  int instant = 0;
  int corners = 0;
  double rms_px = 0.0;
  bool rejected = false;
};

struct RigSolution {
  int reference = -1;                    // index into the cameras
  std::vector<RigCameraResult> cameras;  // one per input camera, same order
  std::vector<RigViewResidual> view_residuals;
  double rms_px = 0.0;  // over every used corner
  int instants = 0;     // board instants in the adjustment
  int iterations = 0;
  std::vector<std::string> errors;  // one per camera that could not be solved
};

// Throws std::invalid_argument when nothing can be solved (no camera with enough views, fewer than
// two cameras, bad indices); a camera without views or without a shared instant is reported in its
// result and in errors, the others are solved.
RigSolution solve_rig(const std::vector<RigCameraInput>& cameras, const std::vector<RigView>& views,
                      const TargetSpec& target, const RigSolveOptions& options = {});

/// A solved camera placed in map, p_map = T_map_ref p_ref, as the extrinsics file and the
/// triangulator take it: its calibration, T_map_camera, and its pose covariance (translation, then
/// rotation) rotated from the reference frame into map.
geometry::RigCamera rig_camera_in_map(const RigCameraResult& camera, const geometry::Transform& T_map_ref,
                                      const std::string& frame_id);

/// T_camera_board (p_camera = T_camera_board * p_board) from one view: IPPE, then LM refinement;
/// nullopt when it fails, the view has fewer than 4 corners or the board lands behind the camera.
std::optional<geometry::Transform> board_pose(const TargetView& view, const TargetSpec& target,
                                              const camera::CameraCalibration& calibration);

}  // namespace mcl::calib
