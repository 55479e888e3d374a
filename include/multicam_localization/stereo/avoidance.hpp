// The source's escape-direction rule on a disparity map: split it into a 3x3 grid, measure how much
// of each cell is nearer than a threat distance, raise a threat when a cell is too full, steer
// towards the least occupied cell (with hysteresis so the choice does not flicker).
#pragma once

#include "multicam_localization/stereo/rectification.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <string>
#include <vector>

namespace mcl::stereo {

struct AvoidanceParams {
  double threat_distance_m = 1.5;     // a pixel nearer than this is an obstacle
  double occupancy_threshold = 0.2;   // a cell with a larger obstacle share raises the threat flag
  double min_valid_fraction = 0.2;    // a cell with fewer valid pixels is unknown: never chosen
  // Hysteresis: switch away from the current cell only if another one is at least this much less
  // occupied (absolute share), or if the current one becomes unknown.
  double switch_margin = 0.1;
  // nearest_m is robust: the depth that only this share of the cell's valid pixels is nearer than
  // (a few mismatched pixels must not read as a wall at 10 cm).
  double nearest_percentile = 0.01;
  std::string validate() const;
};

struct AvoidanceResult {
  // Row-major from the top-left (0 1 2 / 3 4 5 / 6 7 8), as msg/Avoidance.
  std::array<float, 9> occupancy{};       // share of the cell's valid pixels nearer than threat_distance_m
  std::array<float, 9> valid_fraction{};  // share of the cell's pixels with a valid disparity
  std::array<float, 9> nearest_m{};       // robust nearest depth (see nearest_percentile); +inf when none
  std::array<cv::Rect, 9> cells{};        // pixel rectangles of the cells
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

// Debug view: the disparity colour-mapped (near = warm, invalid = black) with the grid, each cell's
// occupancy, and the chosen cell outlined. max_disparity_px scales the colours.
cv::Mat draw_avoidance(const cv::Mat& disparity, const AvoidanceResult& result, float max_disparity_px);

class AvoidanceGrid {
 public:
  // Throws std::invalid_argument when params are invalid (see validate).
  AvoidanceGrid(const RectifiedGeometry& geometry, const AvoidanceParams& params = AvoidanceParams());
  void set_params(const AvoidanceParams& params);
  const AvoidanceParams& params() const { return params_; }

  // disparity: CV_32F pixels (NaN/inf or below the disparity offset = invalid or infinitely far).
  // area: the part of the image the grid covers (the matcher's valid ROI; empty = whole image).
  AvoidanceResult update(const cv::Mat& disparity, cv::Rect area = cv::Rect());
  // Forget the previous choice (the next update chooses without hysteresis).
  void reset() { previous_cell_ = -1; }

 private:
  RectifiedGeometry geometry_;
  AvoidanceParams params_;
  int previous_cell_ = -1;
  std::vector<int> histogram_;  // disparity histogram of one cell, 1/16 px bins
};

}  // namespace mcl::stereo
