// Chessboard geometry shared by intrinsic, stereo and extrinsic calibration: inner-corner grid,
// object points, and the corner finder used when the detect module's CheckerboardDetector is not
// available.
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

namespace mcl::calib {

// A chessboard by its inner corners (OpenCV's patternSize): cols x rows, square edge in metres.
struct BoardSpec {
  int cols = 9;
  int rows = 6;
  double square_size_m = 0.025;

  // "9x6" -> cols 9, rows 6. Throws std::invalid_argument on anything else.
  static BoardSpec parse(const std::string& text, double square_size_m);
  int corner_count() const { return cols * rows; }
  // Throws std::invalid_argument when the board cannot be used (fewer than 2x2 inner corners,
  // a non-positive square size, a square board whose orientation is ambiguous is allowed).
  void check() const;
};

// Board corners in the board frame (z = 0), row-major as cv::findChessboardCorners orders them:
// index r * cols + c at (c * s, r * s, 0).
std::vector<cv::Point3f> board_object_points(const BoardSpec& board);

// cornerSubPix settings of the detect module's CheckerboardDetector. half_window_px 0 = automatic
// (from the corner spacing, so the window never reaches the next corner). OpenCV's sample (which
// made opencv-doc's left_intrinsics.yml) used a fixed 11 px half window with epsilon 0.1.
struct CornerRefinement {
  int half_window_px = 0;
  double epsilon_px = 0.001;
};

// Finds and refines the inner corners in an 8-bit image (grey or BGR) with the detect module's
// CheckerboardDetector: the search runs on a copy downscaled to at most 640 px wide (with
// CALIB_CB_FAST_CHECK when `fast_check`), so an image without a board is rejected in a few
// milliseconds; corners are refined with cornerSubPix at full resolution and returned in the
// detector's canonical order. Returns nullopt when the full board is not found.
std::optional<std::vector<cv::Point2f>> find_board_corners(const cv::Mat& image, const BoardSpec& board,
                                                           bool fast_check = true,
                                                           const CornerRefinement& refinement = {});

// Sharpness of an image as the variance of its Laplacian (grey levels^2): low values mean blur.
double laplacian_variance(const cv::Mat& image);

}  // namespace mcl::calib
