#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

namespace mcl::detect {

void validate(const CheckerboardParams& p) {
  if (p.cols < 2 || p.rows < 2)
    throw std::invalid_argument("checkerboard detector: cols and rows (inner corners) must both be >= 2");
  if (p.detect_max_width_px < 0) throw std::invalid_argument("checkerboard detector: detect_max_width_px must be >= 0");
  if (p.subpix_half_window_px < 0)
    throw std::invalid_argument("checkerboard detector: subpix_half_window_px must be >= 0");
  if (!(p.subpix_epsilon_px > 0)) throw std::invalid_argument("checkerboard detector: subpix_epsilon_px must be > 0");
  if (!(p.corner_variance_px2 >= 0))
    throw std::invalid_argument("checkerboard detector: corner_variance_px2 must be >= 0");
}

CheckerboardDetector::CheckerboardDetector(CheckerboardParams params) : params_(params) { validate(params_); }

std::vector<cv::Point2f> canonical_corner_order(const std::vector<cv::Point2f>& corners, int cols, int rows) {
  if (cols < 2 || rows < 2 || corners.size() != static_cast<size_t>(cols) * rows)
    throw std::invalid_argument("canonical_corner_order: expected cols * rows corners in a grid of at least 2 x 2");
  // Candidate orderings: index maps (r, c) of the output grid -> input index. For a square grid the
  // transposed grids are candidates too.
  struct Candidate {
    int out_cols, out_rows;
    std::function<int(int, int)> index;  // (row, col) in the output -> input index
  };
  std::vector<Candidate> candidates;
  for (int flip = 0; flip < 4; ++flip) {
    const bool flip_r = flip & 1, flip_c = flip & 2;
    candidates.push_back(
        {cols, rows, [=](int r, int c) { return (flip_r ? rows - 1 - r : r) * cols + (flip_c ? cols - 1 - c : c); }});
    if (cols == rows)
      candidates.push_back(
          {cols, rows, [=](int r, int c) { return (flip_r ? rows - 1 - c : c) * cols + (flip_c ? cols - 1 - r : r); }});
  }
  const Candidate* best = nullptr;
  double best_key = std::numeric_limits<double>::infinity();
  for (const auto& cand : candidates) {
    const cv::Point2f p0 = corners[cand.index(0, 0)];
    const cv::Point2f row_dir = corners[cand.index(0, cand.out_cols - 1)] - p0;
    const cv::Point2f col_dir = corners[cand.index(cand.out_rows - 1, 0)] - p0;
    if (row_dir.x * col_dir.y - row_dir.y * col_dir.x <= 0) continue;
    const double key = p0.x + p0.y;
    if (key < best_key) best_key = key, best = &cand;
  }
  if (!best) return corners;  // degenerate (collinear) grid: keep OpenCV's order
  std::vector<cv::Point2f> out;
  out.reserve(corners.size());
  for (int r = 0; r < best->out_rows; ++r)
    for (int c = 0; c < best->out_cols; ++c) out.push_back(corners[best->index(r, c)]);
  return out;
}

namespace {

// The image as 8-bit grey (a view of it when it already is); throws unless it is 8-bit grey or BGR.
cv::Mat grey_image(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("checkerboard detector: expected a non-empty 8-bit grey or BGR image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  return grey;
}

// The quad search on a copy at most detect_max_width_px wide (corners scaled back to full
// resolution), else the sector-based detector at full size when sb_fallback; false when neither
// finds the board.
bool find_corners_downscaled(const cv::Mat& grey, const CheckerboardParams& p, std::vector<cv::Point2f>& corners) {
  const cv::Size pattern(p.cols, p.rows);
  const double scale = (p.detect_max_width_px > 0 && grey.cols > p.detect_max_width_px)
                           ? static_cast<double>(p.detect_max_width_px) / grey.cols
                           : 1.0;
  cv::Mat small;
  if (scale < 1.0)
    cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  else
    small = grey;
  // The fast check (what CALIB_CB_FAST_CHECK runs first) rejects a frame without a board in a few
  // ms on the small copy; it is called here so that a board it accepts but the quad search cannot
  // assemble (small or steeply foreshortened squares: the sim's floor board at 3-5 m is 3:1 with
  // squares 7 px tall on the 640 copy) can still go to the sector-based detector at full size.
  if (p.fast_check && cv::checkChessboard(small, pattern) == 0) return false;
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (cv::findChessboardCorners(small, pattern, corners, flags)) {
    // Small-image pixel centre u maps to full-resolution (u + 0.5) / scale - 0.5.
    const float sx = static_cast<float>(grey.cols) / small.cols, sy = static_cast<float>(grey.rows) / small.rows;
    for (auto& c : corners) c = cv::Point2f((c.x + 0.5f) * sx - 0.5f, (c.y + 0.5f) * sy - 0.5f);
    return true;
  }
  return p.sb_fallback &&
         cv::findChessboardCornersSB(grey, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE);
}

// cornerSubPix's half window: subpix_half_window_px, or when that is 0 three tenths of the
// smallest spacing between neighbouring corners (2..11 px).
int subpix_half_window_px(const std::vector<cv::Point2f>& corners, const CheckerboardParams& p) {
  if (p.subpix_half_window_px != 0) return p.subpix_half_window_px;
  double spacing = std::numeric_limits<double>::infinity();
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c < p.cols; ++c) {
      const cv::Point2f q = corners[r * p.cols + c];
      if (c + 1 < p.cols) spacing = std::min<double>(spacing, cv::norm(corners[r * p.cols + c + 1] - q));
      if (r + 1 < p.rows) spacing = std::min<double>(spacing, cv::norm(corners[(r + 1) * p.cols + c] - q));
    }
  return std::clamp(static_cast<int>(0.3 * spacing), 2, 11);
}

// Appends the full-resolution corners to set as Observations, in canonical order.
void append_corner_observations(const std::vector<cv::Point2f>& found, const CheckerboardParams& p,
                                ObservationSet& set) {
  const std::vector<cv::Point2f> corners = canonical_corner_order(found, p.cols, p.rows);
  for (size_t i = 0; i < corners.size(); ++i) {
    Observation o;
    o.label = static_cast<int>(i);
    o.class_name = "checkerboard";
    o.pixel = Eigen::Vector2d(corners[i].x, corners[i].y);
    o.covariance_px2 = p.corner_variance_px2 * Eigen::Matrix2d::Identity();
    set.observations.push_back(o);
  }
}

}  // namespace

ObservationSet CheckerboardDetector::detect(const cv::Mat& image) const {
  const cv::Mat grey = grey_image(image);
  ObservationSet set;
  set.detector = "checkerboard";
  set.image_width = image.cols;
  set.image_height = image.rows;
  set.board_cols = params_.cols;
  set.board_rows = params_.rows;
  const cv::Size pattern(params_.cols, params_.rows);
  std::vector<cv::Point2f> corners;
  if (params_.use_sb) {
    // The sector-based detector is already sub-pixel accurate; it has no fast-check mode.
    if (!cv::findChessboardCornersSB(grey, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
      return set;
  } else {
    if (!find_corners_downscaled(grey, params_, corners)) return set;
    // Both starts end with the same cornerSubPix (the sector-based corners are ~0.3-0.6 px from it
    // on opencv-doc's boards without CALIB_CB_ACCURACY, which costs ~4x more).
    const int half = subpix_half_window_px(corners, params_);
    cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 40, params_.subpix_epsilon_px));
  }
  append_corner_observations(corners, params_, set);
  return set;
}

}  // namespace mcl::detect
