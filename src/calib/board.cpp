#include "multicam_localization/calib/board.hpp"

#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::calib {

BoardSpec BoardSpec::parse(const std::string& text, double square_size_m) {
  BoardSpec board;
  const auto x = text.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    size_t used = 0;
    board.cols = std::stoi(text.substr(0, x), &used);
    if (used != x) throw std::invalid_argument("junk");
    const std::string rows = text.substr(x + 1);
    board.rows = std::stoi(rows, &used);
    if (used != rows.size()) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw std::invalid_argument("board size '" + text +
                                "' is not COLSxROWS of inner corners (e.g. 9x6 for a board of 10x7 squares)");
  }
  board.square_size_m = square_size_m;
  board.check();
  return board;
}

void BoardSpec::check() const {
  if (cols < 2 || rows < 2) {
    throw std::invalid_argument("board must have at least 2x2 inner corners, got " + std::to_string(cols) + "x" +
                                std::to_string(rows) + " (count inner corners, not squares)");
  }
  if (!(square_size_m > 0.0) || !std::isfinite(square_size_m)) {
    throw std::invalid_argument("board square size must be a positive number of metres, got " +
                                std::to_string(square_size_m));
  }
}

std::vector<cv::Point3f> board_object_points(const BoardSpec& board) {
  board.check();
  std::vector<cv::Point3f> points;
  points.reserve(board.corner_count());
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      points.emplace_back(static_cast<float>(c * board.square_size_m), static_cast<float>(r * board.square_size_m),
                          0.f);
    }
  }
  return points;
}

namespace {

cv::Mat to_grey(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("empty image: check that the camera delivers frames");
  if (image.depth() != CV_8U) throw std::invalid_argument("board detection needs an 8-bit image");
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

}  // namespace

std::optional<std::vector<cv::Point2f>> find_board_corners(const cv::Mat& image, const BoardSpec& board,
                                                           bool fast_check, const CornerRefinement& refinement) {
  board.check();
  detect::CheckerboardParams params;
  params.cols = board.cols;
  params.rows = board.rows;
  params.fast_check = fast_check;
  params.subpix_half_window_px = refinement.half_window_px;
  params.subpix_epsilon_px = refinement.epsilon_px;
  const detect::ObservationSet set = detect::CheckerboardDetector(params).detect(to_grey(image));
  if (static_cast<int>(set.observations.size()) != board.corner_count()) return std::nullopt;
  std::vector<cv::Point2f> corners;
  corners.reserve(set.observations.size());
  for (const auto& o : set.observations)
    corners.emplace_back(static_cast<float>(o.pixel.x()), static_cast<float>(o.pixel.y()));
  return corners;
}

double laplacian_variance(const cv::Mat& image) {
  const cv::Mat grey = to_grey(image);
  cv::Mat lap;
  cv::Laplacian(grey, lap, CV_64F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(lap, mean, stddev);
  return stddev[0] * stddev[0];
}

}  // namespace mcl::calib
