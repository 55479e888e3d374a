// The source's escape-direction rule on a disparity map: split it into a 3x3 grid, measure how much
// of each cell is nearer than a threat distance, raise a threat when a cell is too full, steer
// towards the least occupied cell (with hysteresis so the choice does not flicker).
#pragma once

#include "multicam_localization/stereo/rectification.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace mcl::stereo {

struct AvoidanceParams {
  double threat_distance_m = 1.5;    // a pixel nearer than this is an obstacle
  double occupancy_threshold = 0.2;  // a cell with a larger obstacle share raises the threat flag
  double min_valid_fraction = 0.2;   // a cell with fewer valid pixels is unknown: never chosen
  // Hysteresis: switch away from the current cell only if another one is at least this much less
  // occupied (absolute share), or if the current one becomes unknown.
  double switch_margin = 0.1;
  // nearest_m is robust: the depth that only this share of the cell's valid pixels is nearer than
  // (a few mismatched pixels must not read as a wall at 10 cm).
  double nearest_percentile = 0.01;
  // With a ground plane (AvoidanceGrid::set_ground_plane), a pixel whose 3-D point is less than this
  // high above it is floor: valid (seen free) but never an obstacle. A forward camera sees the
  // floor nearer than any useful threat distance in its lower cells.
  double min_obstacle_height_m = 0.05;
  /// "" when valid; else every problem ("; "-separated), each naming the field and its range.
  std::string validate() const;
};

// The floor in the left rectified optical frame: height(P) = normal . P + offset_m, normal a unit
// vector pointing up (away from the floor).
struct GroundPlane {
  cv::Vec3d normal{0.0, -1.0, 0.0};
  double offset_m = 0.0;
  /// The height (m) above the plane of p (left rectified optical frame, m).
  double height_m(const cv::Vec3d& p) const { return normal.dot(p) + offset_m; }
};
// The plane z = 0 of a frame g (base_link on the floor, REP-105's base_footprint) seen from the
// rectified left view, given where that view is in g: R_g_rect (row-major 3x3) and t_g_rect (m).
// Throws std::invalid_argument when R is not a rotation.
GroundPlane ground_plane_from_pose(const cv::Matx33d& R_g_rect, const cv::Vec3d& t_g_rect);
// The same from the unrectified left camera's pose in g (R_g_camera, t_g_camera) and its rectifying
// rotation R_rect_camera (camera_info's R, camera -> rectified): T_g_rect = T_g_camera * R_rect_camera^T.
GroundPlane ground_plane_from_camera_pose(const cv::Matx33d& R_g_camera, const cv::Vec3d& t_g_camera,
                                          const cv::Matx33d& R_rect_camera);

struct AvoidanceResult {
  // Row-major from the top-left (0 1 2 / 3 4 5 / 6 7 8), as msg/Avoidance.
  std::array<float, 9> occupancy{};        // share of the cell's valid pixels nearer than threat_distance_m
  std::array<float, 9> valid_fraction{};   // share of the cell's pixels with a valid disparity
  std::array<float, 9> nearest_m{};        // robust nearest obstacle depth (see nearest_percentile); +inf when none
  std::array<float, 9> ground_fraction{};  // share of the cell's valid pixels that are floor (0 without a ground plane)
  std::array<cv::Rect, 9> cells{};         // pixel rectangles of the cells
  int chosen_cell = 4;
  double yaw_rad = 0;    // positive to the right (+x optical)
  double pitch_rad = 0;  // positive downwards (+y optical)
  bool threat = false;
  double threat_distance_m = 0;
};

// Cell i of a 3x3 grid over `area`, row-major from the top-left; cells share the remainder pixels
// so the nine tile `area` exactly.
cv::Rect grid_cell(const cv::Rect& area, int index);
// Angles from the optical axis to pixel (u, v) of the rectified left camera: atan((u - cx) / fx),
// atan((v - cy) / fy).
double yaw_to_pixel(const RectifiedGeometry& geometry, double u);
double pitch_to_pixel(const RectifiedGeometry& geometry, double v);

// Debug view: the disparity colour-mapped (near = warm, invalid = black) with the grid (white),
// each cell's occupancy, and the chosen cell outlined (green, red under threat). max_disparity_px
// scales the colours. Throws std::invalid_argument for a non-CV_32F disparity.
cv::Mat draw_avoidance(const cv::Mat& disparity, const AvoidanceResult& result, float max_disparity_px);

class AvoidanceGrid {
 public:
  // Throws std::invalid_argument when params are invalid (see validate).
  AvoidanceGrid(const RectifiedGeometry& geometry, const AvoidanceParams& params = AvoidanceParams());
  void set_params(const AvoidanceParams& params);
  const AvoidanceParams& params() const { return params_; }
  // Floor removal on (see AvoidanceParams::min_obstacle_height_m) or off (nullopt, the default:
  // every valid pixel nearer than the threat distance is an obstacle).
  void set_ground_plane(const std::optional<GroundPlane>& plane) { ground_ = plane; }
  const std::optional<GroundPlane>& ground_plane() const { return ground_; }

  // disparity: CV_32F pixels (NaN/inf or below the disparity offset = invalid or infinitely far).
  // area: the part of the image the grid covers (the matcher's valid ROI; empty = whole image).
  AvoidanceResult update(const cv::Mat& disparity, cv::Rect area = cv::Rect());
  // Forget the previous choice (the next update chooses without hysteresis).
  void reset() { previous_cell_ = -1; }

 private:
  RectifiedGeometry geometry_;
  AvoidanceParams params_;
  int previous_cell_ = -1;
  std::optional<GroundPlane> ground_;
  std::vector<int> histogram_;  // disparity histogram of one cell, 1/16 px bins

  /// Cell i's valid, ground and near shares and its nearest depth into r; flags a threat.
  void measure_cell(const cv::Mat& disparity, int i, AvoidanceResult& r);
  /// The least occupied known cell (ties: nearest the centre; the previous one unless another is
  /// better by switch_margin), and the heading to it.
  void choose_cell(AvoidanceResult& r);
};

}  // namespace mcl::stereo
