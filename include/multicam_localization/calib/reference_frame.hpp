// The lab frame `map` from numbered reference points (seed 001 section 3.3.1): coordinates given
// directly, or recovered from the measured distance matrix by classical multidimensional scaling
// (MDS) followed by a least-squares refinement. Convention: point 1 is the origin, x points toward
// point 2, point 3 lies on the +y side, z is up (0, or the given heights).
// Also the automatic numbering of a floor checkerboard from 3 reference points (seed 001 Fig. 11b)
// and the corner geometry of AprilTags with known poses in map.
#pragma once

#include "multicam_localization/calib/board.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <map>
#include <string>
#include <vector>

namespace mcl::calib {

struct ReferenceFrameFit {
  std::vector<Eigen::Vector3d> points;  // in map, same order as the input
  double rms_residual_m = 0.0;          // RMS of (measured - fitted) distances
  double max_residual_m = 0.0;
  // Residual of each measured pair (i < j), same order as the upper triangle.
  std::vector<double> pair_residuals_m;
};

// `distances_m` is symmetric N x N (N >= 3), every pair measured, zero diagonal. `heights_m`
// (empty = all 0) gives each point's z; MDS then works on the horizontal distances. Throws std::invalid_argument for a
// non-symmetric or non-finite matrix, fewer than 3 points, or collinear points (degenerate: no y axis).
ReferenceFrameFit points_from_distance_matrix(const Eigen::MatrixXd& distances_m,
                                              const std::vector<double>& heights_m = {});

// Re-expresses arbitrary coordinates in the convention above (for points given in a survey
// frame): rigid transform so that point 0 -> origin, point 1 on +x, point 2 on the +y side, z up.
geometry::Transform frame_from_three_points(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                                            const Eigen::Vector3d& p3);

// Floor checkerboard numbered from three reference points placed at its corners (seed 001
// Fig. 11b): corner 0 is the inner corner nearest point 1, the index runs first toward point 2
// (board.cols corners), then row by row toward point 3 (board.rows rows).
struct FloorBoard {
  BoardSpec board;  // cols = corners along point 1 -> point 2, rows = along point 1 -> point 3
  // Position of corner 0 relative to point 1, in the board axes (along 1->2, along 1->3), metres;
  // one square each when the points sit on the outer corners of a borderless board.
  Eigen::Vector2d first_corner_offset_m{0.0, 0.0};
};
// Map coordinates of every corner in the numbering above, from the map positions of the points.
std::vector<Eigen::Vector3d> floor_board_points_map(const FloorBoard& board, const Eigen::Vector3d& p1_map,
                                                    const Eigen::Vector3d& p2_map, const Eigen::Vector3d& p3_map);
// Renumbers corners detected as a detected_cols x detected_rows grid (row-major, any of its 8
// symmetries) in that numbering, using the pixels where points 1, 2, 3 appear in the same image:
// the grid corner nearest point 1 becomes corner 0, the grid axis pointing toward point 2 becomes
// the first axis. Throws std::invalid_argument when the grid cannot match board (size mismatch:
// wrong --board) or the points do not tell the axes apart.
std::vector<cv::Point2f> number_board_corners(const std::vector<cv::Point2f>& detected, int detected_cols,
                                              int detected_rows, const BoardSpec& board, const cv::Point2f& px1,
                                              const cv::Point2f& px2, const cv::Point2f& px3);

// An AprilTag with a known pose in map. The tag frame is libapriltag's (apriltag_pose.c): origin at
// the tag centre, corners p[0..3] at (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2), z = 0.
struct TagPose {
  int id = 0;
  double size_m = 0.0;  // edge of the black square
  geometry::Transform T_map_tag = geometry::Transform::Identity();
};
/// The tag's corners p[0..3] in map (metres). Throws std::invalid_argument unless size_m > 0.
std::vector<Eigen::Vector3d> tag_corners_map(const TagPose& tag);

}  // namespace mcl::calib
