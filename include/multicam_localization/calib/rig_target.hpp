// Waved calibration targets for rig calibration: a chessboard, a ChArUco board (OpenCV's aruco
// contrib module) and an AprilGrid (Kalibr's layout, tag36h11 through libapriltag). Each detection
// gives corner ids and pixels, so a partly hidden ChArUco board or AprilGrid still gives a view;
// object_points()[id] is that corner in the board frame (z = 0).
#pragma once

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace mcl::calib {

enum class TargetKind { chessboard, charuco, aprilgrid };

// Spec strings (metres):
//   chessboard:COLSxROWS:SQUARE_M                        COLSxROWS inner corners
//   charuco:COLSxROWS:SQUARE_M:MARKER_M:DICT[:inverted]  COLSxROWS squares, DICT e.g. DICT_4X4_1000
//   aprilgrid:COLSxROWS:TAG_M:SPACING_RATIO              COLSxROWS tags, gap = SPACING_RATIO * TAG_M
// Board frames: chessboard and ChArUco as OpenCV (x along a row, y down the printed board, z into
// it; ChArUco corner (0, 0) is the inner corner of the top-left black square); AprilGrid as Kalibr
// (origin at tag 0's bottom-left corner, tag 0 bottom-left, ids row-major along x then up y, z out of
// the board toward the viewer).
struct TargetSpec {
  TargetKind kind = TargetKind::chessboard;
  int cols = 0, rows = 0;
  double square_m = 0.0;       // chessboard / ChArUco square side, AprilGrid tag side (black square)
  double marker_m = 0.0;       // ChArUco marker side
  std::string dictionary;      // ChArUco
  bool inverted = false;       // ChArUco printed white-on-black
  double spacing_ratio = 0.0;  // AprilGrid

  // Throws std::invalid_argument with the expected form when `text` is malformed.
  static TargetSpec parse(const std::string& text);
  std::string to_string() const;
  int corner_count() const;
  // object_points()[id]: the corner with that id in the board frame.
  std::vector<cv::Point3f> object_points() const;
  // A chessboard's corners are found without identity: the same board may come out in either of
  // its two 180-degree orientations. True for a chessboard (the solver resolves it per view).
  bool ambiguous_orientation() const { return kind == TargetKind::chessboard; }
  // Id of each corner after turning the board by 180 degrees (chessboard only; identity otherwise).
  std::vector<int> rotated_ids() const;
  // Printed board outer size (metres), and where a board point lands on the printed texture
  // (render()): pixel = margin_px + texture_m(point) * px_per_m.
  cv::Size2d board_size_m() const;
  cv::Point2d texture_m(const cv::Point3f& board_point) const;
};

// One detection: corner ids (ascending, unique) and their pixels (OpenCV convention, pixel
// centres at integers).
struct TargetView {
  std::vector<int> ids;
  std::vector<cv::Point2f> pixels;
  /// True when nothing was detected (no corners).
  bool empty() const { return ids.empty(); }
};

class TargetDetector {
 public:
  // Views with fewer than min_corners corners are returned empty (a chessboard needs all).
  explicit TargetDetector(TargetSpec spec, int min_corners = 6);
  ~TargetDetector();
  TargetDetector(const TargetDetector&) = delete;
  TargetDetector& operator=(const TargetDetector&) = delete;

  // 8-bit grey or BGR image. Thread-safe.
  TargetView detect(const cv::Mat& image) const;
  const TargetSpec& spec() const { return spec_; }

 private:
  TargetSpec spec_;
  int min_corners_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The printed board as an 8-bit grey image: px_per_m pixels per metre, margin_px of white around
// (black around for an inverted ChArUco). A board point p lands at pixel margin_px +
// texture_m(p) * px_per_m - 0.5 (pixel centres at integers). For the simulator and the tests.
cv::Mat render_target(const TargetSpec& spec, double px_per_m, int margin_px);

}  // namespace mcl::calib
