// Intrinsic calibration against OpenCV's own published result for its sample images
// (opencv-doc left01..14.jpg, left_intrinsics.yml made by the calibration sample with flags=2,
// CALIB_FIX_ASPECT_RATIO), and against synthetic views with exact truth.
#include "multicam_localization/calib/intrinsic.hpp"
#include "multicam_localization/calib/intrinsic_report.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <random>

using namespace mcl::calib;

namespace {

std::vector<std::string> opencv_left_images() {
  std::vector<std::string> paths;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/left%02d.jpg", i);
    const std::string path = std::string(MCL_OPENCV_DATA_DIR) + name;
    if (std::filesystem::exists(path)) paths.push_back(path);
  }
  return paths;
}

struct Reference {
  cv::Mat K, D;
  double rms = 0;
  int flags = 0, nframes = 0;
  double aspect = 1;
};

Reference read_reference() {
  cv::FileStorage fs(std::string(MCL_OPENCV_DATA_DIR) + "/left_intrinsics.yml", cv::FileStorage::READ);
  Reference r;
  if (!fs.isOpened()) return r;
  fs["camera_matrix"] >> r.K;
  fs["distortion_coefficients"] >> r.D;
  fs["avg_reprojection_error"] >> r.rms;
  fs["flags"] >> r.flags;
  fs["nframes"] >> r.nframes;
  fs["aspectRatio"] >> r.aspect;
  return r;
}

}  // namespace

TEST(Intrinsic, MatchesOpenCvReferenceOnLeftImages) {
  const Reference ref = read_reference();
  ASSERT_FALSE(ref.K.empty()) << "opencv-doc's left_intrinsics.yml is missing";
  const BoardSpec board{9, 6, 0.025};
  std::vector<std::vector<cv::Point2f>> views;
  cv::Size size;
  for (const auto& path : opencv_left_images()) {
    const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << path;
    size = img.size();
    // The reference's corner refinement: cornerSubPix with an 11 px half window, epsilon 0.1.
    auto corners = find_board_corners(img, board, true, CornerRefinement{11, 0.1});
    ASSERT_TRUE(corners) << "no board in " << path;
    views.push_back(*corners);
  }
  ASSERT_EQ(static_cast<int>(views.size()), ref.nframes);

  IntrinsicOptions opt;
  opt.fix_aspect_ratio = true;
  opt.aspect_ratio = ref.aspect;
  opt.outlier_factor = 0;  // the reference used every view
  ASSERT_EQ(opt.opencv_flags(), ref.flags);
  const auto res = calibrate_intrinsics(views, size, board, opt, "left");
  const double fx_ref = ref.K.at<double>(0, 0);
  std::printf("opencv-doc left: rms %.4f px (reference %.4f), fx %.3f (reference %.3f), cx %.2f cy %.2f\n", res.rms_px,
              ref.rms, res.calibration.K(0, 0), fx_ref, res.calibration.K(0, 2), res.calibration.K(1, 2));
  EXPECT_NEAR(res.rms_px, ref.rms, 0.02 * ref.rms);
  EXPECT_NEAR(res.calibration.K(0, 0), fx_ref, 0.005 * fx_ref);
  EXPECT_NEAR(res.calibration.K(1, 1), fx_ref, 0.005 * fx_ref);
  EXPECT_NEAR(res.calibration.K(0, 2), ref.K.at<double>(0, 2), 2.0);
  EXPECT_NEAR(res.calibration.K(1, 2), ref.K.at<double>(1, 2), 2.0);
  EXPECT_EQ(res.per_view_rms_px.size(), views.size());
  EXPECT_EQ(res.calibration.distortion_model, "plumb_bob");
  EXPECT_TRUE(res.calibration.validate().empty());

  // Outlier rejection drops left02 (1.18 px in the reference, the only view above 0.4 px).
  IntrinsicOptions robust = opt;
  robust.outlier_factor = 3.0;
  const auto res2 = calibrate_intrinsics(views, size, board, robust, "left");
  ASSERT_EQ(res2.rejected_views.size(), 1u);
  EXPECT_EQ(res2.rejected_views[0], 1);
  EXPECT_LT(res2.rms_px, res.rms_px);
}

// Our default refinement (the detector's automatic window, ~0.3 x the corner spacing, instead of the
// reference's 11 px that reaches past the neighbouring corners on these small boards) halves the
// RMS; fx moves by about 0.5 %.
TEST(Intrinsic, AutomaticRefinementWindowOnLeftImages) {
  const Reference ref = read_reference();
  ASSERT_FALSE(ref.K.empty());
  const BoardSpec board{9, 6, 0.025};
  std::vector<std::vector<cv::Point2f>> views;
  for (const auto& path : opencv_left_images()) {
    auto corners = find_board_corners(cv::imread(path, cv::IMREAD_GRAYSCALE), board);
    ASSERT_TRUE(corners) << path;
    views.push_back(*corners);
  }
  IntrinsicOptions opt;
  opt.fix_aspect_ratio = true;
  opt.outlier_factor = 0;
  const auto res = calibrate_intrinsics(views, {640, 480}, board, opt);
  std::printf("opencv-doc left, automatic window: rms %.4f px, fx %.3f\n", res.rms_px, res.calibration.K(0, 0));
  EXPECT_LT(res.rms_px, 0.6 * ref.rms);
  EXPECT_NEAR(res.calibration.K(0, 0), ref.K.at<double>(0, 0), 0.01 * ref.K.at<double>(0, 0));
}

TEST(Intrinsic, RejectsNoBoardImageAndWrongBoardSize) {
  const auto paths = opencv_left_images();
  ASSERT_FALSE(paths.empty());
  const cv::Mat img = cv::imread(paths[0], cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(find_board_corners(img, BoardSpec{7, 5, 0.025}));
  EXPECT_FALSE(find_board_corners(cv::Mat(720, 1280, CV_8UC1, cv::Scalar(128)), BoardSpec{9, 6, 0.025}));
  EXPECT_THROW(BoardSpec::parse("9by6", 0.025), std::invalid_argument);
  EXPECT_THROW(BoardSpec::parse("9x6", -1), std::invalid_argument);
  EXPECT_EQ(BoardSpec::parse("9x6", 0.025).rows, 6);
}

namespace {

// Synthetic views of a board seen by a known camera.
std::vector<std::vector<cv::Point2f>> synthetic_views(const cv::Mat& K, const cv::Mat& D, const BoardSpec& board, int n,
                                                      double noise_px, bool fisheye = false) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-0.5, 0.5), off(-0.12, 0.12), depth(0.35, 0.6);
  std::normal_distribution<double> noise(0.0, noise_px);
  const auto obj = board_object_points(board);
  std::vector<std::vector<cv::Point2f>> views;
  const double cx = (board.cols - 1) * board.square_size_m / 2, cy = (board.rows - 1) * board.square_size_m / 2;
  while (static_cast<int>(views.size()) < n) {
    cv::Vec3d rvec(ang(rng), ang(rng), ang(rng) * 0.5);
    cv::Matx33d R;
    cv::Rodrigues(rvec, R);
    const cv::Vec3d centre_cam(off(rng), off(rng) * 0.7, depth(rng));
    const cv::Vec3d tvec = centre_cam - R * cv::Vec3d(cx, cy, 0);
    std::vector<cv::Point2f> px;
    if (fisheye) {
      std::vector<cv::Point3d> o(obj.begin(), obj.end());
      std::vector<cv::Point2d> p;
      cv::fisheye::projectPoints(o, p, rvec, tvec, K, D);
      for (auto& q : p) px.emplace_back(q.x, q.y);
    } else {
      cv::projectPoints(obj, rvec, tvec, K, D, px);
    }
    bool inside = true;
    for (auto& p : px) {
      p.x += noise(rng);
      p.y += noise(rng);
      inside = inside && p.x > 0 && p.y > 0 && p.x < 1279 && p.y < 719;
    }
    if (inside) views.push_back(px);
  }
  return views;
}

}  // namespace

TEST(Intrinsic, RecoversSyntheticCameraAndRationalModel) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 1000, 0, 640, 0, 1000, 360, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(5, 1) << -0.2, 0.08, 0.0005, -0.0003, -0.01);
  const BoardSpec board{9, 6, 0.03};
  const auto views = synthetic_views(K, D, board, 20, 0.1);
  IntrinsicOptions opt;
  const auto res = calibrate_intrinsics(views, {1280, 720}, board, opt);
  EXPECT_NEAR(res.calibration.K(0, 0), 1000, 3);
  EXPECT_NEAR(res.calibration.K(1, 1), 1000, 3);
  EXPECT_NEAR(res.calibration.K(0, 2), 640, 3);
  EXPECT_NEAR(res.calibration.K(1, 2), 360, 3);
  EXPECT_NEAR(res.calibration.D[0], -0.2, 0.01);
  EXPECT_NEAR(res.rms_px, 0.1 * std::sqrt(2.0) * std::sqrt(1 - 15.0 / (2 * 54 * 20)), 0.02);  // noise floor
  EXPECT_TRUE(res.rejected_views.empty());

  opt.rational_model = true;
  const auto rat = calibrate_intrinsics(views, {1280, 720}, board, opt);
  EXPECT_EQ(rat.calibration.distortion_model, "rational_polynomial");
  EXPECT_EQ(rat.calibration.D.size(), 8u);
  EXPECT_NEAR(rat.calibration.K(0, 0), 1000, 5);

  opt = {};
  opt.zero_tangential = true;
  opt.fix_k3 = true;
  const auto ztan = calibrate_intrinsics(views, {1280, 720}, board, opt);
  EXPECT_EQ(ztan.calibration.D[2], 0.0);
  EXPECT_EQ(ztan.calibration.D[3], 0.0);
  EXPECT_EQ(ztan.calibration.D[4], 0.0);
}

TEST(Intrinsic, RejectsCorruptedView) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 1000, 0, 640, 0, 1000, 360, 0, 0, 1);
  const cv::Mat D = cv::Mat::zeros(5, 1, CV_64F);
  const BoardSpec board{9, 6, 0.03};
  auto views = synthetic_views(K, D, board, 12, 0.1);
  std::mt19937 rng(3);
  std::normal_distribution<double> big(0.0, 4.0);
  for (auto& p : views[5]) p += cv::Point2f(big(rng), big(rng));
  const auto res = calibrate_intrinsics(views, {1280, 720}, board, IntrinsicOptions{});
  ASSERT_EQ(res.rejected_views, std::vector<int>{5});
  EXPECT_EQ(res.used_views.size(), 11u);
  EXPECT_NEAR(res.calibration.K(0, 0), 1000, 3);
  EXPECT_LT(res.rms_px, 0.2);
}

TEST(Intrinsic, FisheyeModel) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 600, 0, 640, 0, 600, 360, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(4, 1) << 0.05, -0.01, 0.002, -0.0005);
  const BoardSpec board{9, 6, 0.03};
  const auto views = synthetic_views(K, D, board, 15, 0.05, true);
  IntrinsicOptions opt;
  opt.fisheye = true;
  const auto res = calibrate_intrinsics(views, {1280, 720}, board, opt);
  EXPECT_EQ(res.calibration.distortion_model, "equidistant");
  EXPECT_EQ(res.calibration.D.size(), 4u);
  EXPECT_NEAR(res.calibration.K(0, 0), 600, 3);
  EXPECT_LT(res.rms_px, 0.15);
}

TEST(Intrinsic, BadInputThrowsWithAdvice) {
  const BoardSpec board{9, 6, 0.03};
  std::vector<std::vector<cv::Point2f>> views(5, std::vector<cv::Point2f>(54, {1, 1}));
  views[2].pop_back();
  EXPECT_THROW(calibrate_intrinsics(views, {640, 480}, board, {}), std::invalid_argument);
  views.resize(1);
  EXPECT_THROW(calibrate_intrinsics(views, {640, 480}, board, {}), std::invalid_argument);
  std::vector<std::vector<cv::Point2f>> nan_views(5, std::vector<cv::Point2f>(54, {1, 1}));
  nan_views[1][3].x = NAN;
  EXPECT_THROW(calibrate_intrinsics(nan_views, {640, 480}, board, {}), std::invalid_argument);
}

TEST(Intrinsic, FocalSanityCheckSeed001Eq6) {
  // 1280 px * 3.6 mm / 3.67 mm = 1255.6 px; the report accepted +-100 px.
  auto ok = check_focal_length(1300, 1280, 3.6, 3.67, 100.0 / 1255.0);
  EXPECT_TRUE(ok.checked);
  EXPECT_NEAR(ok.expected_fx_px, 1255.59, 0.01);
  EXPECT_TRUE(ok.ok);
  auto bad = check_focal_length(1400, 1280, 3.6, 3.67, 100.0 / 1255.0);
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.message.find("expected"), std::string::npos);
  EXPECT_FALSE(check_focal_length(1400, 1280, 0, 3.67, 0.1).checked);
}

TEST(Intrinsic, CoverageLikeCameraCalibration) {
  const BoardSpec board{3, 2, 0.1};
  // A 200x100 px axis-aligned board in the top-left corner of a 1000x500 image.
  std::vector<cv::Point2f> c{{0, 0}, {100, 0}, {200, 0}, {0, 100}, {100, 100}, {200, 100}};
  const auto p = view_params(c, board, {1000, 500});
  const double border = std::sqrt(200.0 * 100.0);
  EXPECT_NEAR(p.x, std::max(0.0, (100 - border / 2) / (1000 - border)), 1e-9);
  EXPECT_NEAR(p.size, std::sqrt(20000.0 / 500000.0), 1e-9);
  EXPECT_NEAR(p.skew, 0.0, 1e-9);
  auto moved = c;
  for (auto& q : moved) q += cv::Point2f(790, 390);
  const auto p2 = view_params(moved, board, {1000, 500});
  EXPECT_NEAR(p2.x, (890 - border / 2) / (1000 - border), 1e-9);
  EXPECT_NEAR(p2.y, 1.0, 1e-9);  // clamped
  EXPECT_TRUE(adds_coverage(p2, {p}));
  EXPECT_FALSE(adds_coverage(p, {p}));
  const auto cov = coverage_of({p, p2});
  EXPECT_NEAR(cov.x, std::min(1.0, (p2.x - p.x) / 0.7), 1e-9);
  EXPECT_FALSE(cov.good_enough());
}

namespace {

// Renders the 9x6 board (white margin of one square) seen by a known camera into a 640x480 8-bit
// image, like opencv-doc's left*.jpg: 3x3 supersampling through each sub-pixel's exact undistorted
// ray, a lens blur, sensor noise, JPEG quality 90. `undistorted` holds the normalized ray of each
// sub-pixel (computed once per camera).
cv::Mat render_board(const cv::Mat& undistorted, const BoardSpec& board, const cv::Vec3d& rvec, const cv::Vec3d& tvec,
                     std::mt19937& rng) {
  constexpr int s = 3;
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  const cv::Vec3d n(R(0, 2), R(1, 2), R(2, 2));  // board normal in the camera
  const double d = n.dot(tvec);
  const double sq = board.square_size_m;
  cv::Mat img(480, 640, CV_32F);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      double acc = 0;
      for (int j = 0; j < s; ++j)
        for (int i = 0; i < s; ++i) {
          const cv::Vec2f xy = undistorted.at<cv::Vec2f>(v * s + j, u * s + i);
          const cv::Vec3d ray(xy[0], xy[1], 1.0);
          const double t = d / n.dot(ray);
          const cv::Vec3d b = R.t() * (t * ray - tvec);         // board coordinates
          const double bx = b[0] / sq + 1, by = b[1] / sq + 1;  // squares from the outer corner
          double value = 200;                                   // white margin and white squares
          if (bx >= 0 && by >= 0 && bx < board.cols + 1 && by < board.rows + 1 &&
              (static_cast<int>(bx) + static_cast<int>(by)) % 2 == 0)
            value = 30;
          if (bx < -1 || by < -1 || bx > board.cols + 2 || by > board.rows + 2) value = 110;  // background
          acc += value;
        }
      img.at<float>(v, u) = static_cast<float>(acc / (s * s));
    }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  cv::Mat noise(img.size(), CV_32F);
  cv::randn(noise, 0, 2.0);
  img += noise;
  cv::Mat out;
  img.convertTo(out, CV_8U);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", out, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  (void)rng;
  return cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
}

}  // namespace

// Which corner refinement recovers the true focal length: opencv-doc's reference refinement (11 px
// half window, epsilon 0.1) or our default (window ~0.3 x the corner spacing, epsilon 0.001), on
// renders of opencv-doc's setup (640x480, fx 536, its distortion, 9x6 board 25 mm) with exact
// truth. At opencv-doc's scale (0.3-0.5 m: corner spacing 27-45 px, like left01..14's 22-45 px)
// both are within 0.1 %; with smaller boards (0.45-0.75 m: 18-30 px) the 11 px window reaches
// the neighbouring corners and biases fx (+0.3 %) while the default stays within 0.1 %. This is
// why the default stays; the 0.5 % gap between the two on the real left images is not a bias of
// the default that these renders reproduce.
TEST(Intrinsic, CornerRefinementAgainstRenderedTruth) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 536.0, 0, 342.3, 0, 536.0, 235.5, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(5, 1) << -0.265, -0.047, 0.0018, -0.0003, 0.25);
  const BoardSpec board{9, 6, 0.025};
  constexpr int s = 3;
  std::vector<cv::Point2f> sub;
  for (int v = 0; v < 480 * s; ++v)
    for (int u = 0; u < 640 * s; ++u) sub.emplace_back((u + 0.5f) / s - 0.5f, (v + 0.5f) / s - 0.5f);
  std::vector<cv::Point2f> und;
  cv::undistortPoints(sub, und, K, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-10));
  const cv::Mat undistorted = cv::Mat(und).reshape(2, 480 * s).clone();

  const auto fx_errors = [&](double depth_min, double depth_max) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ang(-0.45, 0.45), off(-0.06, 0.06), depth(depth_min, depth_max);
    cv::theRNG().state = 12345;
    std::vector<std::vector<cv::Point2f>> reference_views, default_views;
    const double cxb = (board.cols - 1) * board.square_size_m / 2, cyb = (board.rows - 1) * board.square_size_m / 2;
    int attempts = 0;
    while (reference_views.size() < 13 && attempts++ < 200) {
      const cv::Vec3d rvec(ang(rng), ang(rng), ang(rng) * 0.4);
      cv::Matx33d R;
      cv::Rodrigues(rvec, R);
      const cv::Vec3d tvec = cv::Vec3d(off(rng), off(rng), depth(rng)) - R * cv::Vec3d(cxb, cyb, 0);
      const cv::Mat img = render_board(undistorted, board, rvec, tvec, rng);
      const auto ref = find_board_corners(img, board, true, CornerRefinement{11, 0.1});
      const auto def = find_board_corners(img, board);
      if (!ref || !def) continue;
      reference_views.push_back(*ref);
      default_views.push_back(*def);
    }
    EXPECT_EQ(reference_views.size(), 13u);
    IntrinsicOptions opt;
    opt.fix_aspect_ratio = true;
    opt.outlier_factor = 0;
    const auto with_ref = calibrate_intrinsics(reference_views, {640, 480}, board, opt);
    const auto with_def = calibrate_intrinsics(default_views, {640, 480}, board, opt);
    const double err_ref = 100 * (with_ref.calibration.K(0, 0) / 536.0 - 1);
    const double err_def = 100 * (with_def.calibration.K(0, 0) / 536.0 - 1);
    std::printf(
        "rendered opencv-doc setup at %.2f-%.2f m (fx 536): reference refinement fx %.3f (%+.3f%%, rms %.3f px),"
        " default fx %.3f (%+.3f%%, rms %.3f px)\n",
        depth_min, depth_max, with_ref.calibration.K(0, 0), err_ref, with_ref.rms_px, with_def.calibration.K(0, 0),
        err_def, with_def.rms_px);
    return std::make_pair(err_ref, err_def);
  };
  const auto [ref_near, def_near] = fx_errors(0.3, 0.5);
  EXPECT_LT(std::abs(ref_near), 0.1);
  EXPECT_LT(std::abs(def_near), 0.1);
  const auto [ref_far, def_far] = fx_errors(0.45, 0.75);
  EXPECT_LT(std::abs(def_far), 0.1);
  EXPECT_GT(std::abs(ref_far), 2.0 * std::abs(def_far));
}

// What the intrinsic_calibrator logs and answers: the progress line, and when a result is refused.
TEST(IntrinsicReport, ProgressLineAndRejection) {
  mcl::calib::CollectorProgress p;
  p.frames = 40;
  p.added = 12;
  p.no_board = 3;
  p.blurred = 2;
  p.duplicates = 23;
  p.coverage = {0.5, 1.25, 1.0, 0.125};
  EXPECT_EQ(mcl::calib::describe_progress(p),
            "12 views (40 frames, 3 without board, 2 blurred, 23 duplicates), coverage x 0.50 y 1.25 size 1.00 skew "
            "0.12, rms estimate nan px");
  p.rms_estimate_px = 0.2345;
  EXPECT_NE(mcl::calib::describe_progress(p).find("rms estimate 0.234 px"), std::string::npos);

  mcl::calib::IntrinsicResult r;
  r.rms_px = 0.4;
  EXPECT_EQ(mcl::calib::intrinsic_rejection(r, 1.0), "");
  EXPECT_EQ(mcl::calib::warnings_suffix(r), "");
  r.warnings = {"few views", "k3 large"};
  EXPECT_EQ(mcl::calib::warnings_suffix(r), "; few views; k3 large");
  EXPECT_EQ(mcl::calib::intrinsic_rejection(r, 0.3),
            "RMS 0.400000 px exceeds ~max_rms_px 0.300000: nothing saved; hold the board still, check ~board and "
            "~square_size_m, collect sharper views; few views; k3 large");
  r.rms_px = std::nan("");
  EXPECT_NE(mcl::calib::intrinsic_rejection(r, 1.0), "");  // NaN is never within the limit
  r.rms_px = 0.4;
  r.focal_check.checked = true;
  r.focal_check.ok = false;
  r.focal_check.message = "fx 900 px, expected 1255 px";
  EXPECT_EQ(mcl::calib::intrinsic_rejection(r, 1.0),
            "focal length check failed, nothing saved: fx 900 px, expected 1255 px");
}
