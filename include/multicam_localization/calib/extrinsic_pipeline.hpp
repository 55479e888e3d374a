// One camera's extrinsics from its image, shared by the extrinsic_calibrator node and mcloc:
// detect the reference points (colour blobs, numbered by PnP consistency), the floor board
// (numbered from reference points 1, 2, 3), AprilTags with known poses, or all of them together,
// then PnP.
//
// Why "all" exists: in a quality-10 JPEG (what the lab streams) a colour blob's centroid is off by
// up to 3 px, because the 4:2:0 chroma the colour test reads is half resolution and coarsely
// quantized; six such points leave a camera 4-5 m away 5-20 mm off (test_sim_extrinsics). The
// ellipse-versus-disc-centre bias of a floor disc seen obliquely is below 0.1 px there, so
// correcting it would not help. Checkerboard and tag corners come from luminance and are found to
// ~0.2 px; combining them (weighted by each target's noise) brings every sim camera within 3 mm.
#pragma once

#include "multicam_localization/calib/bundle_adjustment.hpp"
#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic.hpp"
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"

#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

namespace mcl::calib {

struct ExtrinsicInputs {
  ReferencePoints reference;          // numbered points, the optional floor board and tags
  detect::BlobDetectorParams blobs;   // how the reference points look (one colour class)
  detect::AprilTagParams tags;        // default: full-resolution quad search (decimate 1), see default_tag_params
  double max_numbering_rms_px = 3.0;  // best blob numbering must reproject below this
  // Image noise of each target kind for the weighted PnP of method "all" (px). Corners measured on
  // the sim's quality-10 JPEG renders: board 0.19-0.25 px, tags 0.13-0.35 px RMS. Blobs use their
  // detector's centroid covariance (BlobDetectorParams::edge_sigma_px), at least min_blob_sigma_px.
  double board_corner_sigma_px = 0.2;
  double tag_corner_sigma_px = 0.2;
  double min_blob_sigma_px = 0.3;
  PnpOptions pnp;
};

// Default blob parameters for orange reference points (OpenCV HSV 5..22, S >= 120, V >= 90,
// circularity >= 0.3 since floor discs are seen as ellipses).
detect::BlobDetectorParams default_reference_blob_params();
// tag36h11, quad search at full resolution: floor tags seen obliquely from 4-5 m are 15-20 px tall.
detect::AprilTagParams default_tag_params();
// The methods solve_camera_from_image accepts.
const std::vector<std::string>& extrinsic_methods();

struct CameraSolution {
  PnpResult pose;
  std::vector<Eigen::Vector3d> points_map;  // the correspondences used
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> sigmas_px;  // the noise assumed for each (weights of the final PnP)
  std::string method;             // "points", "board", "tags" or "all"
  int blobs_detected = 0;
  int reference_points_used = 0;  // correspondences of each kind
  int board_corners_used = 0;
  int tag_corners_used = 0;
  std::vector<int> tag_ids;        // the configured tags seen
  std::vector<std::string> notes;  // targets configured but not used, and why
};

// method "points", "board", "tags" or "all":
//  - points: every reference point must be visible; numbering by PnP consistency.
//  - board: the floor board of the reference file (found with cv::findChessboardCornersSB at full
//    resolution), numbered from reference points 1, 2, 3 seen as blobs: of the grid's symmetries,
//    the one whose pose puts points 1, 2, 3 on blobs (they need not sit at the board's corners).
//  - tags: the AprilTags of the reference file (ids make the numbering).
//  - all: whatever of the three is configured and seen: a first pose from the tags (or, without
//    tags, from the numbered points), which then numbers the visible blobs and the board corners
//    by their predicted positions; one PnP weighted by each target's noise. Needs at least the tags
//    or all the reference points; a board or tag configured but not found is a note, not a failure.
// Throws std::invalid_argument / std::runtime_error with what to do (no blobs, too few, ambiguous
// numbering, board not found, wrong board size, no tags configured or seen, unknown method).
CameraSolution solve_camera_from_image(const std::string& method, const cv::Mat& bgr,
                                       const camera::CameraCalibration& calib, const ExtrinsicInputs& inputs);

// The joint refinement of the extrinsic_calibrator node: every camera's solution in one bundle
// adjustment (Ceres, Huber loss, each observation weighted by its sigma), the target points fixed
// (surveyed), starting from each solution's pose. calibrations[k] and names[k] go with solutions[k].
BaResult refine_solutions_jointly(const std::vector<CameraSolution>& solutions,
                                  const std::vector<camera::CameraCalibration>& calibrations,
                                  const std::vector<std::string>& names, const BaOptions& options = {});

// Every renumbering of a detected detected_cols x detected_rows grid (row-major) as the board's
// cols x rows grid, row-major: the 4 flips, and the 4 transposed ones when the sizes allow (none
// when the grid does not match the board). A planar board alone cannot tell them apart.
std::vector<std::vector<Eigen::Vector2d>> board_grid_symmetries(const std::vector<cv::Point2f>& detected,
                                                                int detected_cols, int detected_rows,
                                                                const BoardSpec& board);

// Numbers a detected floor-board grid (detected_cols x detected_rows, row-major, any of its
// symmetries) by the projection of the board's map points under a pose estimate: the grid symmetry
// closest to the prediction wins. Returns the pixels in the order of `board_points_map`, or
// nullopt when no symmetry fits within a third of the smallest corner spacing or the best is
// not clearly better than the next (a pose too poor to tell them apart). `rms_px` receives the fit.
std::optional<std::vector<Eigen::Vector2d>> number_board_by_pose(
    const std::vector<cv::Point2f>& detected, int detected_cols, int detected_rows, const FloorBoard& board,
    const std::vector<Eigen::Vector3d>& board_points_map, const camera::CameraCalibration& calib,
    const geometry::Transform& T_camera_map, double* rms_px = nullptr);

}  // namespace mcl::calib
