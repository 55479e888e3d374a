#include "multicam_localization/calib/stereo.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <stdexcept>

namespace mcl::calib {

std::vector<cv::Point2f> align_grid_order(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right,
                                          const BoardSpec& board) {
  const int cols = board.cols, rows = board.rows;
  const auto dirs = [&](const std::vector<cv::Point2f>& g) {
    const cv::Point2f row = g[cols - 1] - g[0], col = g[(rows - 1) * cols] - g[0];
    return std::make_pair(row * (1.0f / static_cast<float>(cv::norm(row))),
                          col * (1.0f / static_cast<float>(cv::norm(col))));
  };
  const auto [lr, lc] = dirs(left);
  std::vector<std::vector<cv::Point2f>> candidates{right, std::vector<cv::Point2f>(right.rbegin(), right.rend())};
  if (cols == rows) {
    for (int turn = 0; turn < 2; ++turn) {
      std::vector<cv::Point2f> t(right.size());
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c)
          t[r * cols + c] = turn == 0 ? right[c * cols + (cols - 1 - r)] : right[(rows - 1 - c) * cols + r];
      candidates.push_back(t);
    }
  }
  double best = -1e9;
  std::vector<cv::Point2f> out = right;
  for (const auto& cand : candidates) {
    const auto [rr, rc] = dirs(cand);
    const double score = rr.dot(lr) + rc.dot(lc);
    if (score > best) {
      best = score;
      out = cand;
    }
  }
  return out;
}

namespace {

// The pairs with both sides seen, the right grid in the left's corner order.
struct BoardPairs {
  std::vector<std::vector<cv::Point2f>> left, right;
};

BoardPairs usable_pairs(const std::vector<std::vector<cv::Point2f>>& left_views,
                        const std::vector<std::vector<cv::Point2f>>& right_views, const BoardSpec& board) {
  BoardPairs pairs;
  for (size_t i = 0; i < left_views.size(); ++i) {
    if (left_views[i].empty() || right_views[i].empty()) continue;
    if (static_cast<int>(left_views[i].size()) != board.corner_count() ||
        static_cast<int>(right_views[i].size()) != board.corner_count()) {
      throw std::invalid_argument("stereo pair " + std::to_string(i) + " does not hold " +
                                  std::to_string(board.corner_count()) +
                                  " corners on both sides: check the board size");
    }
    pairs.left.push_back(left_views[i]);
    pairs.right.push_back(align_grid_order(left_views[i], right_views[i], board));
  }
  return pairs;
}

// cv::stereoCalibrate's and cv::stereoRectify's matrices: K and D start as the monocular
// calibrations (refined when options.refine_intrinsics).
struct OpenCvStereo {
  cv::Mat K1, D1, K2, D2;
  cv::Mat R, T, E, F, per_view;
  cv::Mat R1, R2, P1, P2, Q;
  double rms_px = 0.0;
};

OpenCvStereo calibrate_and_rectify(const BoardPairs& pairs, cv::Size image_size, const BoardSpec& board,
                                   const StereoOptions& options, const IntrinsicOptions& mono,
                                   const IntrinsicResult& left, const IntrinsicResult& right) {
  OpenCvStereo s;
  cv::eigen2cv(left.calibration.K, s.K1);
  cv::eigen2cv(right.calibration.K, s.K2);
  s.D1 = cv::Mat(left.calibration.D, true);
  s.D2 = cv::Mat(right.calibration.D, true);
  const std::vector<std::vector<cv::Point3f>> object(pairs.left.size(), board_object_points(board));
  int flags = options.refine_intrinsics ? cv::CALIB_USE_INTRINSIC_GUESS : cv::CALIB_FIX_INTRINSIC;
  flags |= mono.opencv_flags() &
           (cv::CALIB_RATIONAL_MODEL | cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3 | cv::CALIB_FIX_ASPECT_RATIO);
  try {
    s.rms_px = cv::stereoCalibrate(object, pairs.left, pairs.right, s.K1, s.D1, s.K2, s.D2, image_size, s.R, s.T, s.E,
                                   s.F, s.per_view, flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-6));
    cv::stereoRectify(s.K1, s.D1, s.K2, s.D2, image_size, s.R, s.T, s.R1, s.R2, s.P1, s.P2, s.Q,
                      cv::CALIB_ZERO_DISPARITY, options.alpha);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("stereo calibration failed in OpenCV: ") + e.what());
  }
  if (!cv::checkRange(s.R) || !cv::checkRange(s.T) || !cv::checkRange(s.P2)) {
    throw std::runtime_error("stereo calibration returned non-finite values: check that the pairs are synchronized");
  }
  return s;
}

StereoResult stereo_result(const OpenCvStereo& s, const IntrinsicResult& left, const IntrinsicResult& right,
                           int pairs_used) {
  StereoResult out;
  out.rms_px = s.rms_px;
  out.left_rms_px = left.rms_px;
  out.right_rms_px = right.rms_px;
  out.pairs_used = pairs_used;
  for (int i = 0; i < s.per_view.rows; ++i) {
    out.per_view_rms_px.push_back(0.5 * (s.per_view.at<double>(i, 0) + s.per_view.at<double>(i, 1)));
  }
  cv::cv2eigen(s.R, out.R);
  cv::cv2eigen(s.T, out.T);
  cv::cv2eigen(s.Q, out.Q);
  out.baseline_m = out.T.norm();
  out.left = left.calibration;
  out.right = right.calibration;
  cv::cv2eigen(s.K1, out.left.K);
  cv::cv2eigen(s.K2, out.right.K);
  out.left.D.assign(s.D1.begin<double>(), s.D1.end<double>());
  out.right.D.assign(s.D2.begin<double>(), s.D2.end<double>());
  cv::cv2eigen(s.R1, out.left.R);
  cv::cv2eigen(s.R2, out.right.R);
  cv::cv2eigen(s.P1, out.left.P);
  cv::cv2eigen(s.P2, out.right.P);
  return out;
}

}  // namespace

StereoResult calibrate_stereo(const std::vector<std::vector<cv::Point2f>>& left_views,
                              const std::vector<std::vector<cv::Point2f>>& right_views, cv::Size image_size,
                              const BoardSpec& board, const StereoOptions& options, const std::string& left_name,
                              const std::string& right_name) {
  if (left_views.size() != right_views.size()) {
    throw std::invalid_argument("stereo calibration: " + std::to_string(left_views.size()) + " left views but " +
                                std::to_string(right_views.size()) + " right views: give them in pairs");
  }
  if (options.intrinsics.fisheye) throw std::invalid_argument("stereo calibration supports the pinhole model only");
  const BoardPairs pairs = usable_pairs(left_views, right_views, board);
  IntrinsicOptions mono = options.intrinsics;
  mono.outlier_factor = 0;  // keep the pairs aligned
  const auto left = calibrate_intrinsics(pairs.left, image_size, board, mono, left_name);
  const auto right = calibrate_intrinsics(pairs.right, image_size, board, mono, right_name);
  const OpenCvStereo s = calibrate_and_rectify(pairs, image_size, board, options, mono, left, right);
  return stereo_result(s, left, right, static_cast<int>(pairs.left.size()));
}

}  // namespace mcl::calib
