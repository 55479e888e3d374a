// Stereo calibration on opencv-doc left/right01..14 (same board poses seen by both cameras).
#include "multicam_localization/calib/stereo.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>

using namespace mcl::calib;

TEST(Stereo, OpenCvSamplePairsRectifyToCommonRows) {
  const BoardSpec board{9, 6, 0.025};
  std::vector<std::vector<cv::Point2f>> left, right;
  for (int i = 1; i <= 14; ++i) {
    char l[64], r[64];
    std::snprintf(l, sizeof l, "%s/left%02d.jpg", MCL_OPENCV_DATA_DIR, i);
    std::snprintf(r, sizeof r, "%s/right%02d.jpg", MCL_OPENCV_DATA_DIR, i);
    if (!std::filesystem::exists(l) || !std::filesystem::exists(r)) continue;
    auto cl = find_board_corners(cv::imread(l, cv::IMREAD_GRAYSCALE), board);
    auto cr = find_board_corners(cv::imread(r, cv::IMREAD_GRAYSCALE), board);
    if (!cl || !cr) continue;
    left.push_back(*cl);
    right.push_back(align_grid_order(*cl, *cr, board));
  }
  ASSERT_GE(left.size(), 10u);
  StereoOptions opt;
  const auto res = calibrate_stereo(left, right, {640, 480}, board, opt);
  std::printf("stereo: %d pairs, rms %.3f px, baseline %.4f m, left %.3f right %.3f\n", res.pairs_used, res.rms_px,
              res.baseline_m, res.left_rms_px, res.right_rms_px);
  EXPECT_LT(res.rms_px, 1.0);
  // The sample rig is a horizontal pair: the right camera sits along -x of the left (T.x < 0).
  EXPECT_LT(res.T.x(), 0);
  EXPECT_GT(std::abs(res.T.x()), 5 * std::hypot(res.T.y(), res.T.z()));
  // stereo_image_proc's convention: P_right(0,3) = -fx' * baseline, same fx' and cy' in both.
  EXPECT_NEAR(res.right.P(0, 3), -res.right.P(0, 0) * res.baseline_m, 1e-3 * res.right.P(0, 0) * res.baseline_m);
  EXPECT_EQ(res.left.P(0, 3), 0.0);
  EXPECT_DOUBLE_EQ(res.left.P(1, 2), res.right.P(1, 2));
  EXPECT_TRUE(res.left.validate().empty());
  EXPECT_TRUE(res.right.validate().empty());

  // Rectified with each camera's own K, D, R, P, corresponding corners share a row.
  double sq = 0;
  int n = 0;
  for (size_t v = 0; v < left.size(); ++v) {
    std::vector<cv::Point2f> ul, ur;
    cv::Mat K1, K2, R1, R2, P1, P2;
    cv::eigen2cv(res.left.K, K1);
    cv::eigen2cv(res.right.K, K2);
    cv::eigen2cv(res.left.R, R1);
    cv::eigen2cv(res.right.R, R2);
    cv::eigen2cv(res.left.P, P1);
    cv::eigen2cv(res.right.P, P2);
    cv::undistortPoints(left[v], ul, K1, res.left.D, R1, P1);
    cv::undistortPoints(right[v], ur, K2, res.right.D, R2, P2);
    for (size_t k = 0; k < ul.size(); ++k) {
      sq += (ul[k].y - ur[k].y) * (ul[k].y - ur[k].y);
      ++n;
    }
  }
  const double row_rms = std::sqrt(sq / n);
  std::printf("stereo: rectified row difference rms %.3f px\n", row_rms);
  EXPECT_LT(row_rms, 0.5);
  EXPECT_THROW(calibrate_stereo(left, {right.begin(), right.end() - 1}, {640, 480}, board), std::invalid_argument);
}
