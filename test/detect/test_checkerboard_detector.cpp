// CheckerboardDetector on synthetic boards rendered here (known corners) and on opencv-doc's real
// chessboard photos (left01..14.jpg, 9x6 inner corners, with OpenCV's own calibration of them).
#include "multicam_localization/detect/checkerboard_detector.hpp"
#include "render.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <random>

using mcl::detect::canonical_corner_order;
using mcl::detect::CheckerboardDetector;
using mcl::detect::CheckerboardParams;
namespace render = mcl::detect::test;

namespace {

// Board units -> image: square size s px, rotated by angle, translated, mild perspective.
cv::Matx33d board_homography(double s, double angle, cv::Point2d t, double persp) {
  const double c = std::cos(angle), n = std::sin(angle);
  return cv::Matx33d(s * c, -s * n, t.x, s * n, s * c, t.y, persp, 0.3 * persp, 1.0);
}

cv::Point2d apply(const cv::Matx33d& H, double u, double v) {
  const cv::Vec3d p = H * cv::Vec3d(u, v, 1);
  return {p[0] / p[2], p[1] / p[2]};
}

double cross(cv::Point2f a, cv::Point2f b) { return a.x * b.y - a.y * b.x; }

}  // namespace

TEST(CheckerboardDetector, SyntheticBoardCornersAreSubpixelAccurateAndCanonical) {
  const int cols = 9, rows = 6;
  CheckerboardParams p;
  p.cols = cols;
  p.rows = rows;
  const CheckerboardDetector detector(p);
  // Several poses, including one rotated by ~180 deg, where OpenCV starts from the other end.
  for (double angle : {0.1, -0.35, 3.0}) {
    const cv::Point2d t = angle > 2 ? cv::Point2d(1000, 620) : cv::Point2d(250, 150);
    const cv::Matx33d H = board_homography(60, angle, t, 1e-5);
    const cv::Mat img = render::render_checkerboard(cv::Size(1280, 720), cols, rows, H);
    const auto set = detector.detect(img);
    ASSERT_EQ(set.observations.size(), static_cast<size_t>(cols * rows)) << "angle " << angle;
    EXPECT_EQ(set.board_cols, cols);
    EXPECT_EQ(set.board_rows, rows);
    // Match each detected corner to the nearest true corner and check the error.
    std::vector<cv::Point2d> truth;
    for (int j = 1; j <= rows; ++j)
      for (int i = 1; i <= cols; ++i) truth.push_back(apply(H, i, j));
    double max_err = 0;
    for (const auto& o : set.observations) {
      double best = 1e9;
      for (const auto& q : truth) best = std::min(best, std::hypot(o.pixel.x() - q.x, o.pixel.y() - q.y));
      max_err = std::max(max_err, best);
    }
    EXPECT_LT(max_err, 0.1) << "angle " << angle;
    // Canonical order: corner 0 has the smallest x + y of the four outer corners; rows run along
    // +index, the grid turns clockwise on screen.
    auto px = [&](int k) { return cv::Point2f(set.observations[k].pixel.x(), set.observations[k].pixel.y()); };
    const cv::Point2f p0 = px(0), row_end = px(cols - 1), col_end = px((rows - 1) * cols);
    EXPECT_GT(cross(row_end - p0, col_end - p0), 0);
    for (int k : {cols - 1, (rows - 1) * cols, rows * cols - 1}) EXPECT_LT(p0.x + p0.y, px(k).x + px(k).y);
    for (int k = 0; k < cols * rows; ++k) EXPECT_EQ(set.observations[k].label, k);
  }
}

TEST(CheckerboardDetector, CanonicalOrderUndoesEveryGridSymmetry) {
  // A grid in canonical order, then its 180 deg rotation, mirror images and (square) transposes.
  for (int cols : {4, 5}) {
    const int rows = 4;
    std::vector<cv::Point2f> grid;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) grid.emplace_back(100 + 30 * c + 3 * r, 50 + 28 * r - 2 * c);
    ASSERT_EQ(canonical_corner_order(grid, cols, rows), grid);
    std::vector<cv::Point2f> reversed(grid.rbegin(), grid.rend());
    EXPECT_EQ(canonical_corner_order(reversed, cols, rows), grid);
    std::vector<cv::Point2f> mirrored;
    for (int r = 0; r < rows; ++r)
      for (int c = cols - 1; c >= 0; --c) mirrored.push_back(grid[r * cols + c]);
    EXPECT_EQ(canonical_corner_order(mirrored, cols, rows), grid);
    if (cols == rows) {
      std::vector<cv::Point2f> transposed;
      for (int c = 0; c < cols; ++c)
        for (int r = 0; r < rows; ++r) transposed.push_back(grid[r * cols + c]);
      EXPECT_EQ(canonical_corner_order(transposed, cols, rows), grid);
    }
  }
  EXPECT_THROW(canonical_corner_order({{0, 0}}, 3, 3), std::invalid_argument);
}

namespace {
std::vector<std::string> opencv_chessboards() {
  std::vector<std::string> files;
  for (int i = 1; i <= 14; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "%s/left%02d.jpg", MCL_OPENCV_DATA_DIR, i);
    if (std::ifstream(name).good()) files.push_back(name);  // opencv-doc ships no left10.jpg
  }
  return files;
}
}  // namespace

TEST(CheckerboardDetector, RealChessboardsMatchOpenCVAndCalibrateToTheReference) {
  const auto files = opencv_chessboards();
  ASSERT_GE(files.size(), 13u) << "opencv-doc's left*.jpg not found in " << MCL_OPENCV_DATA_DIR;
  const CheckerboardDetector detector{CheckerboardParams{}};  // 9x6 default
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::vector<cv::Point3f>> object_points;
  double sum_diff = 0;
  int n_diff = 0;
  for (const auto& f : files) {
    const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    const auto set = detector.detect(img);
    ASSERT_EQ(set.observations.size(), 54u) << f;
    std::vector<cv::Point2f> ours;
    for (const auto& o : set.observations) ours.emplace_back(o.pixel.x(), o.pixel.y());
    // OpenCV's reference pipeline at full resolution (as its calibration sample does).
    std::vector<cv::Point2f> ref;
    ASSERT_TRUE(cv::findChessboardCorners(img, cv::Size(9, 6), ref)) << f;
    cv::cornerSubPix(img, ref, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
    ref = canonical_corner_order(ref, 9, 6);
    for (size_t k = 0; k < ours.size(); ++k) sum_diff += cv::norm(ours[k] - ref[k]), ++n_diff;
    image_points.push_back(ours);
    std::vector<cv::Point3f> obj;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 9; ++c) obj.emplace_back(c * 0.025f, r * 0.025f, 0.f);
    object_points.push_back(obj);
  }
  const double mean_diff = sum_diff / n_diff;
  std::printf("mean |ours - OpenCV full-res| = %.4f px over %d corners\n", mean_diff, n_diff);
  EXPECT_LT(mean_diff, 0.15);
  // Calibrating from our corners reproduces opencv-doc's left_intrinsics.yml (fx = fy = 535.9,
  // cx = 342.3, cy = 235.6, same flags: fixed aspect ratio).
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D;
  std::vector<cv::Mat> rvecs, tvecs;
  const double rms = cv::calibrateCamera(object_points, image_points, cv::Size(640, 480), K, D, rvecs, tvecs,
                                         cv::CALIB_FIX_ASPECT_RATIO);
  std::printf("calibration from our corners: rms %.3f px, fx %.2f cx %.2f cy %.2f\n", rms, K.at<double>(0, 0),
              K.at<double>(0, 2), K.at<double>(1, 2));
  EXPECT_LT(rms, 0.5);
  EXPECT_NEAR(K.at<double>(0, 0), 535.9, 5.0);
  EXPECT_NEAR(K.at<double>(0, 2), 342.3, 5.0);
  EXPECT_NEAR(K.at<double>(1, 2), 235.6, 5.0);
}

TEST(CheckerboardDetector, DownscaledCoarseSearchOnRealBoards) {
  // The coarse search at half size (as 1280 -> 640 does for the lab's cameras), refined at full size.
  CheckerboardParams p;
  p.detect_max_width_px = 320;
  const CheckerboardDetector detector(p);
  int found = 0;
  const auto files = opencv_chessboards();
  for (const auto& f : files) {
    const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    const auto set = detector.detect(img);
    if (set.observations.size() != 54) continue;
    ++found;
    std::vector<cv::Point2f> ref;
    ASSERT_TRUE(cv::findChessboardCorners(img, cv::Size(9, 6), ref));
    cv::cornerSubPix(img, ref, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
    ref = canonical_corner_order(ref, 9, 6);
    // The reference is OpenCV's full-size pipeline where the sector-based detector (with
    // CALIB_CB_ACCURACY) agrees with it within 0.5 px: on left02 the 11x11 cornerSubPix of the
    // classic pipeline drifts 4-7 px on the board's outer column, where ours agrees with the SB one.
    std::vector<cv::Point2f> sb;
    ASSERT_TRUE(
        cv::findChessboardCornersSB(img, cv::Size(9, 6), sb, cv::CALIB_CB_ACCURACY | cv::CALIB_CB_NORMALIZE_IMAGE));
    sb = canonical_corner_order(sb, 9, 6);
    double sum = 0, worst = 0;
    int n = 0;
    for (size_t k = 0; k < ref.size(); ++k) {
      if (cv::norm(ref[k] - sb[k]) > 0.5) continue;
      const double e = std::hypot(set.observations[k].pixel.x() - ref[k].x, set.observations[k].pixel.y() - ref[k].y);
      sum += e, worst = std::max(worst, e), ++n;
    }
    std::printf(
        "%s: mean %.3f max %.3f px from OpenCV's full-size pipeline (%d corners where both OpenCV detectors agree)\n",
        f.c_str(), sum / std::max(1, n), worst, n);
    EXPECT_GE(n, 40) << f;
    EXPECT_LT(sum / std::max(1, n), 0.25) << f;  // a coarser start; cornerSubPix windows differ too
  }
  std::printf("found %d of %zu boards with the coarse search at 320x240\n", found, files.size());
  EXPECT_GE(found, static_cast<int>(files.size()) - 2);
}

TEST(CheckerboardDetector, SectorBasedOptionFindsRealBoards) {
  CheckerboardParams p;
  p.use_sb = true;
  const CheckerboardDetector detector(p);
  const auto files = opencv_chessboards();
  ASSERT_GE(files.size(), 3u);
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(detector.detect(cv::imread(files[k])).observations.size(), 54u) << files[k];
}

TEST(CheckerboardDetector, FramesWithoutABoardAreRejected) {
  const CheckerboardDetector detector{CheckerboardParams{}};
  // Real photos without a chessboard, and a cluttered synthetic 1280x720 frame.
  for (const char* name : {"aloeL.jpg", "fruits.jpg", "building.jpg"}) {
    const cv::Mat img = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/" + name);
    if (img.empty()) continue;
    EXPECT_TRUE(detector.detect(img).observations.empty()) << name;
  }
  cv::Mat clutter(720, 1280, CV_8UC3);
  cv::randu(clutter, 0, 255);
  cv::GaussianBlur(clutter, clutter, cv::Size(7, 7), 2.0);
  EXPECT_TRUE(detector.detect(clutter).observations.empty());
  // A board of another size is not reported as this one.
  CheckerboardParams other;
  other.cols = 7;
  other.rows = 5;
  const cv::Mat board =
      render::render_checkerboard(cv::Size(1280, 720), 9, 6, board_homography(60, 0.1, {250, 150}, 0));
  EXPECT_EQ(CheckerboardDetector(other).detect(board).observations.size(), 0u);
}

TEST(CheckerboardDetector, BadParametersAndImages) {
  CheckerboardParams p;
  p.cols = 1;
  EXPECT_THROW(CheckerboardDetector{p}, std::invalid_argument);
  const CheckerboardDetector d{CheckerboardParams{}};
  EXPECT_THROW(d.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(d.detect(cv::Mat(10, 10, CV_32F, cv::Scalar(0))), std::invalid_argument);
}
