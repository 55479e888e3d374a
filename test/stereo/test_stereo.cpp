// Stereo module: rectification against cv::stereoRectify's closed form, disparity accuracy on the
// real aloe pair (opencv-doc, ground truth aloeGT.png) against plain OpenCV SGBM measured in the
// same test, synthetic pairs with exact depth, the avoidance grid and its hysteresis, PFM files.
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/pfm.hpp"
#include "multicam_localization/stereo/rectification.hpp"
#include "multicam_localization/stereo/synthetic.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>

namespace ms = mcl::stereo;

namespace {

std::string temp_dir() {
  char tmpl[] = "/tmp/mcl_stereo_XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (!dir) throw std::runtime_error("mkdtemp failed");
  return dir;
}

Eigen::Matrix3d to_eigen3(const cv::Mat& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m.at<double>(r, c);
  return e;
}

struct RawRig {
  cv::Mat K1, D1, K2, D2, R, T, R1, R2, P1, P2, Q;
  cv::Size size{640, 480};
  ms::StereoCalibration calib;
};

// A slightly misaligned, distorted rig rectified by cv::stereoRectify (what camera_calibration does).
RawRig make_raw_rig() {
  RawRig rig;
  rig.K1 = (cv::Mat_<double>(3, 3) << 500, 0, 322, 0, 502, 238, 0, 0, 1);
  rig.K2 = (cv::Mat_<double>(3, 3) << 505, 0, 316, 0, 507, 244, 0, 0, 1);
  rig.D1 = (cv::Mat_<double>(1, 5) << -0.21, 0.05, 0.001, -0.0008, 0);
  rig.D2 = (cv::Mat_<double>(1, 5) << -0.18, 0.04, -0.0006, 0.0009, 0);
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.005), rig.R);
  rig.T = (cv::Mat_<double>(3, 1) << -0.12, 0.003, 0.001);
  cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, rig.size, rig.R, rig.T, rig.R1, rig.R2, rig.P1, rig.P2, rig.Q,
                    cv::CALIB_ZERO_DISPARITY, 0);
  auto fill = [&](mcl::camera::CameraCalibration& c, const cv::Mat& K, const cv::Mat& D, const cv::Mat& Rr,
                  const cv::Mat& P) {
    c.width = rig.size.width;
    c.height = rig.size.height;
    c.K = to_eigen3(K);
    c.D.assign(D.begin<double>(), D.end<double>());
    c.R = to_eigen3(Rr);
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) c.P(r, col) = P.at<double>(r, col);
  };
  fill(rig.calib.left, rig.K1, rig.D1, rig.R1, rig.P1);
  fill(rig.calib.right, rig.K2, rig.D2, rig.R2, rig.P2);
  rig.calib.left.camera_name = "left";
  rig.calib.right.camera_name = "right";
  return rig;
}

// Intensity-weighted centroid in a window around `guess`.
cv::Point2d centroid(const cv::Mat& img, cv::Point2d guess, int radius) {
  double sw = 0, sx = 0, sy = 0;
  for (int y = int(guess.y) - radius; y <= int(guess.y) + radius; ++y)
    for (int x = int(guess.x) - radius; x <= int(guess.x) + radius; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const double w = img.at<uchar>(y, x);
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  return sw > 0 ? cv::Point2d(sx / sw, sy / sw) : cv::Point2d(-1, -1);
}

void draw_dot(cv::Mat& img, cv::Point2d p, double sigma) {
  for (int y = int(p.y) - 6; y <= int(p.y) + 6; ++y)
    for (int x = int(p.x) - 6; x <= int(p.x) + 6; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const double r2 = (x - p.x) * (x - p.x) + (y - p.y) * (y - p.y);
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(img.at<uchar>(y, x) + 250 * std::exp(-r2 / (2 * sigma * sigma)));
    }
}

}  // namespace

TEST(StereoRectification, GeometryFromProjectionMatrices) {
  const RawRig rig = make_raw_rig();
  const auto g = ms::rectified_geometry(rig.calib);
  EXPECT_NEAR(g.baseline_m, cv::norm(rig.T), 1e-9);  // stereoRectify keeps |T| as the baseline
  EXPECT_DOUBLE_EQ(g.fx, rig.P1.at<double>(0, 0));
  EXPECT_DOUBLE_EQ(g.disparity_offset_px(), 0.0);  // CALIB_ZERO_DISPARITY
  EXPECT_NEAR(g.depth_m(g.disparity_px(2.5)), 2.5, 1e-12);
  EXPECT_NEAR(g.disparity_px(2.0), g.fx * g.baseline_m / 2.0, 1e-12);
  EXPECT_TRUE(std::isinf(g.depth_m(0.0)));

  auto swapped = rig.calib;
  std::swap(swapped.left, swapped.right);
  EXPECT_THROW(ms::rectified_geometry(swapped), std::invalid_argument);
  auto mono = rig.calib;
  mono.right.set_monocular_projection();
  EXPECT_THROW(ms::rectified_geometry(mono), std::invalid_argument);
}

TEST(StereoRectification, DotsLandWhereTheRectifiedProjectionSaysOnTheSameRow) {
  const RawRig rig = make_raw_rig();
  ms::Rectifier rectifier(rig.calib);
  ASSERT_FALSE(rectifier.is_identity());
  const auto g = rectifier.geometry();
  // 3D points (left camera frame) on a grid at 1.5 .. 3 m, drawn as Gaussian dots where the
  // distorted raw cameras see them.
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) points.emplace_back(-0.5 + 0.25 * i, -0.3 + 0.2 * j, 1.5 + 0.4 * ((i + j) % 4));
  std::vector<cv::Point2d> raw_left, raw_right;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), rig.K1, rig.D1, raw_left);
  cv::Mat rvec;
  cv::Rodrigues(rig.R, rvec);
  cv::projectPoints(points, rvec, rig.T, rig.K2, rig.D2, raw_right);
  cv::Mat left = cv::Mat::zeros(rig.size, CV_8UC1), right = left.clone();
  for (size_t k = 0; k < points.size(); ++k) {
    draw_dot(left, raw_left[k], 1.5);
    draw_dot(right, raw_right[k], 1.5);
  }
  cv::Mat left_rect, right_rect;
  rectifier.rectify(left, right, left_rect, right_rect);
  int checked = 0;
  for (size_t k = 0; k < points.size(); ++k) {
    // Closed form: X_rect = R1 X, u = P * [X_rect; 1].
    const cv::Mat X = (cv::Mat_<double>(3, 1) << points[k].x, points[k].y, points[k].z);
    const cv::Mat Xr = rig.R1 * X;
    cv::Mat h = (cv::Mat_<double>(4, 1) << Xr.at<double>(0), Xr.at<double>(1), Xr.at<double>(2), 1.0);
    const cv::Mat ql = rig.P1 * h, qr = rig.P2 * h;
    const cv::Point2d pl(ql.at<double>(0) / ql.at<double>(2), ql.at<double>(1) / ql.at<double>(2));
    const cv::Point2d pr(qr.at<double>(0) / qr.at<double>(2), qr.at<double>(1) / qr.at<double>(2));
    if (pl.x < 10 || pl.y < 10 || pr.x < 10 || pr.x > rig.size.width - 10 || pl.y > rig.size.height - 10) continue;
    ASSERT_NEAR(pl.y, pr.y, 1e-9);  // rectified: same row
    EXPECT_NEAR(pl.x - pr.x, g.disparity_px(Xr.at<double>(2)), 1e-6);
    const cv::Point2d cl = centroid(left_rect, pl, 5), cr = centroid(right_rect, pr, 5);
    EXPECT_NEAR(cl.x, pl.x, 0.25) << k;
    EXPECT_NEAR(cl.y, pl.y, 0.25) << k;
    EXPECT_NEAR(cr.x, pr.x, 0.25) << k;
    EXPECT_NEAR(cr.y, pr.y, 0.25) << k;
    ++checked;
  }
  EXPECT_GE(checked, 15);
  EXPECT_THROW(rectifier.rectify(cv::Mat::zeros(100, 100, CV_8UC1), right, left_rect, right_rect),
               std::invalid_argument);
}

TEST(StereoRectification, ReadsStereoYamlWithPathsOrInline) {
  const RawRig rig = make_raw_rig();
  const std::string dir = temp_dir();
  mcl::camera::write_camera_info_file(dir + "/left.yaml", rig.calib.left);
  mcl::camera::write_camera_info_file(dir + "/right.yaml", rig.calib.right);
  {
    std::ofstream(dir + "/stereo.yaml") << "left: left.yaml\nright: " << dir << "/right.yaml\n";
    const auto c = ms::read_stereo_calibration_file(dir + "/stereo.yaml");
    EXPECT_NEAR(ms::rectified_geometry(c).baseline_m, cv::norm(rig.T), 1e-6);
  }
  {
    std::ofstream out(dir + "/inline.yaml");
    out << "left: left.yaml\nright:\n";
    std::istringstream right_yaml(mcl::camera::camera_info_to_yaml(rig.calib.right));
    for (std::string line; std::getline(right_yaml, line);) out << "  " << line << "\n";
  }
  EXPECT_NEAR(ms::rectified_geometry(ms::read_stereo_calibration_file(dir + "/inline.yaml")).baseline_m,
              cv::norm(rig.T), 1e-6);
  std::ofstream(dir + "/bad.yaml") << "left: left.yaml\n";
  try {
    ms::read_stereo_calibration_file(dir + "/bad.yaml");
    FAIL() << "a stereo.yaml without 'right' must be rejected";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("right"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ms::read_stereo_calibration_file(dir + "/missing.yaml"), std::runtime_error);
}

// The real aloe pair (Middlebury 2006, shipped by opencv-doc), at half size so the test stays fast.
// aloeGT.png holds full-resolution disparities in pixels (0 = unknown): ORB matches between the
// views agree with it to 0.2 % (median), so halving the images halves the values.
class AloeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string d = std::string(MCL_OPENCV_DATA_DIR) + "/";
    const cv::Mat l = cv::imread(d + "aloeL.jpg", cv::IMREAD_GRAYSCALE),
                  r = cv::imread(d + "aloeR.jpg", cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(l.empty() || r.empty()) << "opencv-doc's aloe pair is missing in " << d;
    cv::resize(l, left_, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::resize(r, right_, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    gt_ = ms::read_ground_truth_disparity(d + "aloeGT.png", 0.5);
    ASSERT_EQ(gt_.size(), left_.size());
    double max_gt = 0;
    cv::minMaxLoc(gt_, nullptr, &max_gt);
    ASSERT_LT(max_gt, kNumDisparities);
    roi_ = cv::Rect(kNumDisparities, 0, left_.cols - kNumDisparities, left_.rows);
  }
  static constexpr int kNumDisparities = 112;  // ground truth reaches 105.5 px at half size
  cv::Mat left_, right_, gt_;
  cv::Rect roi_;
};

TEST_F(AloeTest, DefaultPipelineIsNoWorseThanPlainOpenCvSgbmAtTwoPixels) {
  ms::MatcherParams plain_params;
  plain_params.method = ms::MatchMethod::kSgbm;
  plain_params.num_disparities = kNumDisparities;
  plain_params.wls = false;
  const auto plain = ms::bad_pixel_stats(ms::opencv_disparity(plain_params, left_, right_), gt_, roi_);

  ms::MatcherParams ours_params;
  ours_params.num_disparities = kNumDisparities;
  ms::DisparityMatcher ours(ours_params);
  const auto& result = ours.compute(left_, right_);
  const auto s = ms::bad_pixel_stats(result.disparity, gt_, roi_);

  ms::MatcherParams accurate_params = ours_params;
  accurate_params.scale = ms::MatchScale::kHalfRight;
  ms::DisparityMatcher accurate(accurate_params);
  const auto a = ms::bad_pixel_stats(accurate.compute(left_, right_).disparity, gt_, roi_);
  std::printf(
      "aloe 641x555: bad1/bad2/density %%  plain SGBM %.2f/%.2f/%.1f  ours half %.2f/%.2f/%.1f  ours half_right "
      "%.2f/%.2f/%.1f\n",
      100 * plain.bad1, 100 * plain.bad2, 100 * plain.density, 100 * s.bad1, 100 * s.bad2, 100 * s.density,
      100 * a.bad1, 100 * a.bad2, 100 * a.density);
  // Sanity of the ground-truth reading: plain SGBM gets most pixels within 2 px (a wrong GT scale
  // would make nearly every pixel bad).
  EXPECT_LT(plain.bad2, 0.20);
  EXPECT_GT(plain.density, 0.85);
  // Measured here: plain SGBM bad-2 14.0 %, ours (half-res matching + full-res WLS) 13.7 %; bad-1
  // 15.2 % vs 18.0 %: half-resolution matching costs sub-pixel precision, which the bound admits.
  EXPECT_LE(s.bad2, plain.bad2 + 0.002);
  EXPECT_LE(s.bad1, plain.bad1 + 0.04);
  EXPECT_GT(s.density, 0.95);  // WLS fills the holes SGBM leaves
  // half_right (left view at full resolution): better than plain SGBM on both (measured 13.8 / 10.2 %).
  EXPECT_LE(a.bad1, plain.bad1);
  EXPECT_LE(a.bad2, plain.bad2 - 0.02);
  // Left border outside the valid ROI is invalid, the confidence is in [0, 1].
  EXPECT_TRUE(std::isnan(result.disparity.at<float>(100, 10)));
  double cmin = 0, cmax = 0;
  cv::minMaxLoc(result.confidence, &cmin, &cmax);
  EXPECT_GE(cmin, 0.0);
  EXPECT_LE(cmax, 1.0 + 1e-6);
}

TEST_F(AloeTest, EveryMethodAndScaleRuns) {
  for (auto method :
       {ms::MatchMethod::kBm, ms::MatchMethod::kSgbm, ms::MatchMethod::kSgbm3way, ms::MatchMethod::kHh4}) {
    for (auto scale : {ms::MatchScale::kHalf, ms::MatchScale::kHalfRight}) {
      ms::MatcherParams p;
      p.method = method;
      p.block_size = method == ms::MatchMethod::kBm ? 7 : 3;
      p.num_disparities = kNumDisparities;
      p.scale = scale;
      ms::DisparityMatcher m(p);
      const auto s = ms::bad_pixel_stats(m.compute(left_, right_).disparity, gt_, roi_);
      EXPECT_LT(s.bad2, 0.25) << ms::name_of(method) << " " << ms::name_of(scale);
    }
  }
}

TEST(StereoMatcher, RejectsBadParametersAndInput) {
  ms::MatcherParams p;
  p.num_disparities = 50;
  EXPECT_THROW(ms::DisparityMatcher{p}, std::invalid_argument);
  p.num_disparities = 64;
  p.block_size = 4;
  EXPECT_THROW(ms::DisparityMatcher{p}, std::invalid_argument);
  p.block_size = 3;
  p.method = ms::MatchMethod::kBm;
  EXPECT_THROW(ms::DisparityMatcher{p}, std::invalid_argument);
  EXPECT_THROW(ms::match_method_from_name("census"), std::invalid_argument);
  EXPECT_EQ(ms::match_method_from_name("sgbm3way"), ms::MatchMethod::kSgbm3way);
  ms::DisparityMatcher m;
  EXPECT_THROW(m.compute(cv::Mat::zeros(240, 320, CV_8UC1), cv::Mat::zeros(240, 321, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(m.compute(cv::Mat::zeros(240, 320, CV_8UC3), cv::Mat::zeros(240, 320, CV_8UC3)), std::invalid_argument);
}

namespace {

ms::RectifiedGeometry small_geometry() {
  ms::RectifiedGeometry g;
  g.width = 320;
  g.height = 240;
  g.fx = g.fy = 300;
  g.cx = g.cx_right = 159.5;
  g.cy = 119.5;
  g.baseline_m = 0.1;
  return g;
}

double median_error(const cv::Mat& disparity, const cv::Mat& truth, cv::Rect region) {
  std::vector<double> e;
  for (int y = region.y; y < region.y + region.height; ++y)
    for (int x = region.x; x < region.x + region.width; ++x) {
      const float d = disparity.at<float>(y, x);
      e.push_back(std::isfinite(d) ? std::abs(d - truth.at<float>(y, x)) : 1e9);
    }
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

}  // namespace

TEST(StereoSynthetic, PlaneAndBoxDisparityIsFocalTimesBaselineOverDepth) {
  const auto g = small_geometry();
  // Plane at 3 m (10 px), box face at 1 m (30 px) in the lower right.
  const auto pair = ms::render_synthetic_pair(g, {{3.0}, {1.0, 0.05, 0.4, 0.05, 0.3}});
  EXPECT_FLOAT_EQ(pair.disparity.at<float>(20, 60), float(300 * 0.1 / 3.0));
  ms::MatcherParams p;
  p.num_disparities = 48;
  ms::DisparityMatcher m(p);
  const auto& r = m.compute(pair.left, pair.right);
  // Interiors, away from the box edges: plane above the box, box centre.
  EXPECT_LT(median_error(r.disparity, pair.disparity, cv::Rect(70, 20, 200, 50)), 0.25);
  const int u0 = int(g.cx + 0.05 * g.fx / 1.0) + 8, v0 = int(g.cy + 0.05 * g.fy / 1.0) + 8;
  EXPECT_LT(median_error(r.disparity, pair.disparity, cv::Rect(u0, v0, 60, 40)), 0.25);
  const double d_box = r.disparity.at<float>(v0 + 20, u0 + 30);
  EXPECT_NEAR(g.depth_m(d_box), 1.0, 0.02);
}

TEST(StereoSynthetic, GridPicksTheFreeCellAndPointsAtItsCentre) {
  const auto g = small_geometry();
  ms::MatcherParams p;
  p.num_disparities = 48;
  ms::DisparityMatcher m(p);
  // Where the grid will be: the matcher's valid ROI (from a first frame of the empty scene).
  const auto clear = ms::render_synthetic_pair(g, {{3.0}});
  const cv::Rect area = m.compute(clear.left, clear.right).valid_roi;
  ms::AvoidanceParams ap;
  ap.threat_distance_m = 1.5;
  ms::AvoidanceGrid grid(g, ap);
  {
    const auto res = grid.update(m.compute(clear.left, clear.right).disparity, area);
    EXPECT_FALSE(res.threat);
    EXPECT_EQ(res.chosen_cell, 4);  // all free: straight on
    for (int i = 0; i < 9; ++i) {
      EXPECT_LT(res.occupancy[i], 0.02) << i;
      EXPECT_NEAR(res.nearest_m[i], 3.0, 0.1) << i;
    }
  }
  // A wall at 1 m everywhere except the top-right cell of the grid (built from the cell's pixel
  // edges back-projected at 1 m), the plane at 3 m behind.
  const cv::Rect free_cell = ms::grid_cell(area, 2);
  const double z = 1.0;
  const double x_split = (free_cell.x - g.cx) / g.fx * z, y_split = (free_cell.y + free_cell.height - g.cy) / g.fy * z;
  const auto blocked =
      ms::render_synthetic_pair(g, {{3.0}, {z, -1e9, 1e9, y_split, 1e9}, {z, -1e9, x_split, -1e9, y_split}});
  grid.reset();
  const auto res = grid.update(m.compute(blocked.left, blocked.right).disparity, area);
  EXPECT_TRUE(res.threat);
  EXPECT_EQ(res.chosen_cell, 2);
  EXPECT_LT(res.occupancy[2], 0.1);
  for (int i : {0, 3, 4, 6, 7, 8}) EXPECT_GT(res.occupancy[i], 0.9) << i;
  EXPECT_NEAR(res.nearest_m[4], 1.0, 0.05);
  // Closed form: the centre of cell 2 spans columns [x0 + 2w/3, x0 + w) and rows [y0, y0 + h/3).
  const double uc = area.x + (area.width * 2 / 3 + area.width - 1) / 2.0;
  const double vc = area.y + (area.height / 3 - 1) / 2.0;
  EXPECT_NEAR(res.yaw_rad, std::atan((uc - 159.5) / 300.0), 1e-12);
  EXPECT_NEAR(res.pitch_rad, std::atan((vc - 119.5) / 300.0), 1e-12);
  EXPECT_GT(res.yaw_rad, 0);    // right
  EXPECT_LT(res.pitch_rad, 0);  // up
}

TEST(StereoAvoidance, HysteresisKeepsTheChoiceUntilAnotherCellIsClearlyFreer) {
  const auto g = small_geometry();
  ms::AvoidanceParams ap;
  ap.threat_distance_m = 1.5;  // disparity 20 px
  ap.switch_margin = 0.1;
  ms::AvoidanceGrid grid(g, ap);
  const cv::Rect area(0, 0, 300, 240);
  // Each cell: share `occ` of its pixels at 1 m (30 px), the rest at 5 m (6 px).
  auto frame = [&](std::array<double, 9> occ) {
    cv::Mat d(240, 320, CV_32F, cv::Scalar(6.0f));
    for (int i = 0; i < 9; ++i) {
      const cv::Rect c = ms::grid_cell(area, i);
      const int rows = int(std::round(occ[i] * c.height));
      d(cv::Rect(c.x, c.y, c.width, rows)).setTo(30.0f);
    }
    return grid.update(d, area);
  };
  auto r = frame({1, 1, 1, 1, 1, 0, 1, 1, 1});
  EXPECT_EQ(r.chosen_cell, 5);
  EXPECT_TRUE(r.threat);
  r = frame({1, 1, 1, 0, 1, 0.05, 1, 1, 1});  // cell 3 freer, but by less than the margin
  EXPECT_EQ(r.chosen_cell, 5);
  EXPECT_NEAR(r.occupancy[5], 0.05, 0.01);
  r = frame({1, 1, 1, 0, 1, 0.5, 1, 1, 1});  // now clearly
  EXPECT_EQ(r.chosen_cell, 3);
  // A cell without valid pixels is unknown: never chosen even though nothing is near in it.
  cv::Mat d(240, 320, CV_32F, cv::Scalar(30.0f));
  d(ms::grid_cell(area, 0)).setTo(std::numeric_limits<float>::quiet_NaN());
  d(ms::grid_cell(area, 8)).setTo(6.0f);
  grid.reset();
  r = grid.update(d, area);
  EXPECT_EQ(r.valid_fraction[0], 0.0f);
  EXPECT_TRUE(std::isinf(r.nearest_m[0]));
  EXPECT_EQ(r.chosen_cell, 8);
  EXPECT_NEAR(r.nearest_m[4], 1.0, 1e-6);
  ap.threat_distance_m = -1;
  EXPECT_THROW(grid.set_params(ap), std::invalid_argument);
}

TEST(StereoPfm, RoundTripWithInfForInvalid) {
  const std::string dir = temp_dir();
  cv::Mat d(3, 4, CV_32F);
  for (int i = 0; i < 12; ++i) d.at<float>(i / 4, i % 4) = 0.5f * i;
  d.at<float>(1, 2) = std::numeric_limits<float>::quiet_NaN();
  ms::write_pfm(dir + "/d.pfm", d);
  std::ifstream in(dir + "/d.pfm", std::ios::binary);
  std::string magic, dims_w, dims_h, scale;
  in >> magic >> dims_w >> dims_h >> scale;
  EXPECT_EQ(magic, "Pf");
  EXPECT_EQ(dims_w + "x" + dims_h, "4x3");
  EXPECT_EQ(scale, "-1.0");  // little-endian
  in.get();
  float first = 0;
  in.read(reinterpret_cast<char*>(&first), 4);
  EXPECT_FLOAT_EQ(first, d.at<float>(2, 0));  // bottom row first
  const cv::Mat back = ms::read_pfm(dir + "/d.pfm");
  EXPECT_TRUE(std::isinf(back.at<float>(1, 2)));
  EXPECT_FLOAT_EQ(back.at<float>(2, 3), 5.5f);
  std::ofstream(dir + "/bad.pfm") << "P6\n1 1\n255\n";
  EXPECT_THROW(ms::read_pfm(dir + "/bad.pfm"), std::runtime_error);
}

TEST(StereoMcloc, DisparityCommandWritesPfmAndReportsTheGrid) {
  const auto g = small_geometry();
  const auto pair = ms::render_synthetic_pair(g, {{3.0}, {1.0, 0.05, 0.4, 0.05, 0.3}});
  const std::string dir = temp_dir();
  cv::imwrite(dir + "/l.png", pair.left);
  cv::imwrite(dir + "/r.png", pair.right);
  const auto calib = ms::rectified_pair_calibration(g.width, g.height, g.fx, g.cx, g.cy, g.baseline_m, g.cx_right);
  mcl::camera::write_camera_info_file(dir + "/left.yaml", calib.left);
  mcl::camera::write_camera_info_file(dir + "/right.yaml", calib.right);
  std::ofstream(dir + "/stereo.yaml") << "left: left.yaml\nright: right.yaml\n";
  const std::string cmd =
      std::string(MCL_BIN_DIR) + "/mcloc disparity --method sgbm3way --wls --num-disparities 48 --calib " + dir +
      "/stereo.yaml --out " + dir + "/d.pfm --json " + dir + "/l.png " + dir + "/r.png > " + dir + "/out.json";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir + "/out.json");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"chosen_cell\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"threat\": true"), std::string::npos) << text;  // the box at 1 m < 1.5 m
  const cv::Mat d = ms::read_pfm(dir + "/d.pfm");
  ASSERT_EQ(d.size(), pair.left.size());
  EXPECT_TRUE(std::isinf(d.at<float>(100, 5)));  // left border: invalid = +inf
  EXPECT_LT(median_error(d, pair.disparity, cv::Rect(70, 20, 200, 50)), 0.25);
  // Usage errors exit 2.
  EXPECT_EQ(
      WEXITSTATUS(std::system(
          (std::string(MCL_BIN_DIR) + "/mcloc disparity --method census --out x.pfm a b > /dev/null 2>&1").c_str())),
      2);
}

// The stereo_avoidance node's reconfigure snapping and its diagnostics' method line.
TEST(MatcherParams, SnappedAndDescribed) {
  mcl::stereo::MatcherParams p;
  p.method = mcl::stereo::MatchMethod::kBm;
  p.num_disparities = 70;
  p.block_size = 2;
  auto s = mcl::stereo::snapped(p);
  EXPECT_EQ(s.num_disparities, 80);
  EXPECT_EQ(s.block_size, 5);  // odd, and BM needs >= 5
  p.method = mcl::stereo::MatchMethod::kSgbm;
  p.num_disparities = 64;
  s = mcl::stereo::snapped(p);
  EXPECT_EQ(s.num_disparities, 64);
  EXPECT_EQ(s.block_size, 3);
  p.block_size = 7;
  EXPECT_EQ(mcl::stereo::snapped(p).block_size, 7);
  EXPECT_TRUE(s.validate().empty()) << s.validate();
  s.scale = mcl::stereo::MatchScale::kHalfRight;
  s.wls = true;
  EXPECT_EQ(mcl::stereo::describe(s), "sgbm half_right + WLS");
  s.wls = false;
  s.method = mcl::stereo::MatchMethod::kSgbm3way;
  s.scale = mcl::stereo::MatchScale::kFull;
  EXPECT_EQ(mcl::stereo::describe(s), "sgbm3way full");
}

// The floor from the unrectified camera's pose and its rectifying rotation equals the floor from the
// rectified view's pose T_g_rect = T_g_camera * R^T.
TEST(GroundPlane, FromCameraPoseAndRectifyingRotation) {
  // Camera 0.4 m up looking forward along x of g (optical z = g x, optical y = -g z), rectified by a
  // small rotation about its y axis.
  const cv::Matx33d R_g_camera(0, 0, 1, -1, 0, 0, 0, -1, 0);
  const double a = 0.05;
  const cv::Matx33d R_rect_camera(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a));
  const cv::Vec3d t(0.1, 0.0, 0.4);
  const auto g = mcl::stereo::ground_plane_from_camera_pose(R_g_camera, t, R_rect_camera);
  const auto ref = mcl::stereo::ground_plane_from_pose(R_g_camera * R_rect_camera.t(), t);
  EXPECT_LT(cv::norm(g.normal - ref.normal), 1e-15);
  EXPECT_EQ(g.offset_m, 0.4);
  // A floor point straight ahead of the camera (g: x 2, z 0) has height 0 in the rectified frame.
  const cv::Vec3d p_g(2.0, 0.0, 0.0);
  const cv::Vec3d p_rect = R_rect_camera * (R_g_camera.t() * (p_g - t));
  EXPECT_NEAR(g.height_m(p_rect), 0.0, 1e-12);
  EXPECT_NEAR(g.height_m(cv::Vec3d(0, 0, 0)), 0.4, 1e-12);  // the camera itself
  EXPECT_THROW(mcl::stereo::ground_plane_from_camera_pose(2.0 * R_g_camera, t, R_rect_camera), std::invalid_argument);
}

// validate() as docs/conventions.md says: every problem, "; "-separated, each naming its field.
TEST(AvoidanceParamsChecks, ValidateNamesEveryProblem) {
  ms::AvoidanceParams ok;
  EXPECT_EQ(ok.validate(), "");
  ms::AvoidanceParams bad;
  bad.threat_distance_m = 0.0;
  bad.switch_margin = 2.0;
  bad.min_obstacle_height_m = std::nan("");
  const std::string problems = bad.validate();
  EXPECT_NE(problems.find("threat_distance_m"), std::string::npos) << problems;
  EXPECT_NE(problems.find("switch_margin"), std::string::npos) << problems;
  EXPECT_NE(problems.find("min_obstacle_height_m"), std::string::npos) << problems;
  EXPECT_EQ(std::count(problems.begin(), problems.end(), ';'), 2) << problems;
}
