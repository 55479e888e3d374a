// Calibration files: config/reference_points.yaml (numbered reference points, by coordinates or by
// a measured distance matrix), tag poses, and config/extrinsics.yaml (map -> <camera>_optical for
// every calibrated camera), plus the numbering of detected blobs as reference points.
#pragma once

#include "multicam_localization/calib/extrinsic.hpp"
#include "multicam_localization/calib/reference_frame.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mcl::calib {

// reference_points.yaml:
//   points:                       # either coordinates in map (metres) ...
//     - {id: 1, x: 0.0, y: 0.0, z: 0.0}
//   distances:                    # ... or the measured distance matrix, rows/columns in id order 1..N
//     - [0.0, 3.0, ...]
//   heights: [0.0, ...]           # optional with distances: z of each point (default 0)
//   board:                        # optional floor checkerboard numbered from points 1, 2, 3
//     {cols: 7, rows: 5, square_size_m: 0.1, first_corner_offset_m: [0.1, 0.1]}
//   tags:                         # optional AprilTags with known poses in map (tags.yaml format below)
//     - {id: 0, size_m: 0.16, position: [0.8, 0.03, 0.0], rpy: [3.14159265, 0.0, 0.0]}
// Coordinates given directly are used as they are (the file defines map). With distances the
// points are placed by classical MDS (point 1 origin, x toward 2, 3 on +y) and fit_rms_m reports
// the residual.
struct ReferencePoints {
  std::vector<int> ids;
  std::vector<Eigen::Vector3d> points_map;
  bool from_distances = false;
  double fit_rms_m = 0.0;
  double fit_max_m = 0.0;
  bool has_board = false;
  FloorBoard board;
  std::vector<TagPose> tags;  // empty when the file has no tags section
  // Position of the point with this id; throws std::invalid_argument when absent.
  const Eigen::Vector3d& point(int id) const;
};
/// Parses reference_points.yaml text, or reads and parses the file (format above). Throws
/// std::invalid_argument for bad content (fewer than 3 points, both or neither of points and distances)
/// and std::runtime_error when the YAML does not parse or the file cannot be opened.
ReferencePoints parse_reference_points_yaml(const std::string& yaml_text);
ReferencePoints read_reference_points_file(const std::string& path);

// tags.yaml: tags: [{id: 0, size_m: 0.16, position: [x, y, z], rpy: [r, p, y]}] (rpy in radians,
// T_map_tag = Rz(y) Ry(p) Rx(r); the tag frame is libapriltag's, see TagPose).
std::vector<TagPose> parse_tag_poses_yaml(const std::string& yaml_text);
std::vector<TagPose> read_tag_poses_file(const std::string& path);

// config/extrinsics.yaml is a camera rig file (geometry/camera_rig.hpp: cameras with inline
// calibration, T_map_camera, pose_covariance), so the triangulator reads it as it is, plus a
// top-level `calibration_report` list with each camera's RMS, point count, method and centre sd,
// and `reference_fit` (how well the measured distance matrix fits the reconstructed points).
struct ExtrinsicReport {
  std::string camera;
  double rms_px = 0.0;
  int points = 0;
  std::string method;
  double centre_sd_m = 0.0;  // sqrt of the trace of the camera centre's covariance
};
struct ReferenceFitReport {
  bool from_distances = false;  // false: coordinates given directly (no fit)
  double rms_m = 0.0;
  double max_m = 0.0;
};
/// The text of config/extrinsics.yaml: the camera rig file, then calibration_report (left out when
/// `report` is empty) and reference_fit.
std::string extrinsics_to_yaml(const std::vector<geometry::RigCamera>& rig, const std::vector<ExtrinsicReport>& report,
                               const ReferenceFitReport& fit = {});
// Atomic (temp, fsync, rename), the previous file kept as <path>.bak.
void write_extrinsics_file(const std::string& path, const std::vector<geometry::RigCamera>& rig,
                           const std::vector<ExtrinsicReport>& report, const ReferenceFitReport& fit = {});

// Numbers detected blobs as the reference points: tries every assignment of points to blobs (for
// N points among M >= N blobs, N <= 8), solves PnP for each and keeps the one with the lowest
// reprojection RMS. Throws std::invalid_argument when fewer blobs than points are visible, and
// std::runtime_error when the best assignment is not clearly better than the next (a symmetric
// layout: give the pixels by hand or colour the points) or its RMS exceeds max_rms_px.
struct Association {
  std::vector<int> blob_of_point;  // per reference point, index into the blobs
  PnpResult pose;
  double second_best_rms_px = 0.0;
};
/// The numbering described above. Also throws std::invalid_argument for fewer than 4 points or more
/// than 8 points / 10 blobs. `pose` is the refined PnP under the best assignment.
Association associate_reference_points(const std::vector<Eigen::Vector3d>& points_map,
                                       const std::vector<Eigen::Vector2d>& blobs,
                                       const camera::CameraCalibration& calib, double max_rms_px = 3.0);

}  // namespace mcl::calib
