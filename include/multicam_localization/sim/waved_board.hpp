// A calibration board waved through the simulated lab by a person: a ChArUco, AprilGrid or
// chessboard texture (calib/rig_target.hpp) carried along a person-height path, turning so that
// every camera sees its printed side in turn, drawn into a camera's rendered frame by exact
// ray-plane intersection through each pixel's undistorted ray (supersampled), hidden by the static
// scene in front of it, with the lab's sensor noise. The truth is T_map_board(t).
#pragma once

#include "multicam_localization/calib/rig_target.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

namespace mcl::sim {

struct WavedBoardParams {
  std::string target = "charuco:7x5:0.1:0.075:DICT_4X4_250";
  double path_radius_m = 1.1;        // the carrier walks an ellipse-like loop around the room centre
  double path_period_s = 40.0;       // one loop
  double height_m = 1.35;            // board centre height (a person holding it at the chest)
  double height_swing_m = 0.25;      // raised and lowered
  double turn_period_s = 16.0;       // the board faces every direction once per turn period
  double tilt_deg = 30.0;            // waved back and forth by up to this much about its axes
  double px_per_m = 2000.0;          // texture resolution
  int supersampling = 3;             // S x S rays per pixel
  double ink = 25.0, paper = 215.0;  // grey levels of the print under the lab's light
};

class WavedBoard {
 public:
  // Precomputes every camera's undistorted ray per pixel. Throws std::invalid_argument for a bad target.
  WavedBoard(const Lab& lab, WavedBoardParams config = {});

  /// The board's target, parsed from config().target.
  const calib::TargetSpec& target() const { return target_; }
  /// The parameters as given.
  const WavedBoardParams& config() const { return config_; }
  // Board frame (the target's, calib/rig_target.hpp) in map at time t.
  geometry::Transform T_map_board(double t) const;
  // Draws the board as camera `camera` sees it at time t into its rendered BGR frame.
  void draw(int camera, double t, cv::Mat& bgr) const;

 private:
  const Lab& lab_;
  WavedBoardParams config_;
  calib::TargetSpec target_;
  std::vector<cv::Mat> texture_levels_;  // CV_32F, level k at px_per_m / 2^k
  int margin_px_ = 0;
  std::vector<cv::Mat> rays_;  // per camera: CV_32FC2 normalized undistorted (x, y) per pixel centre
};

}  // namespace mcl::sim
