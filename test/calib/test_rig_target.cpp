// Waved targets: each kind's corner ids and pixels against a rendered board seen through a known
// camera and pose (the projection of object_points() is the truth), whole and partly hidden.
#include "multicam_localization/calib/rig_target.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

using namespace mcl::calib;

namespace {

struct Scene {
  cv::Mat image;
  std::vector<cv::Point2f> truth;  // truth[id]: projection of object_points()[id]
};

const cv::Matx33d kK(900, 0, 640, 0, 900, 360, 0, 0, 1);

// The board texture warped into a 1280x720 image by the homography of the pose (rvec, tvec).
Scene render_scene(const TargetSpec& spec, const cv::Vec3d& rvec, const cv::Vec3d& tvec, double px_per_m) {
  const int margin = 20;
  const cv::Mat texture = render_target(spec, px_per_m, margin);
  // Texture pixel -> board point: the inverse of the affine map texture_m() (exact, so from 3 points).
  const cv::Point2d o = spec.texture_m({0, 0, 0}), ex = spec.texture_m({1, 0, 0}), ey = spec.texture_m({0, 1, 0});
  const cv::Matx33d tex_from_board(px_per_m * (ex.x - o.x), px_per_m * (ey.x - o.x), margin + px_per_m * o.x - 0.5,
                                   px_per_m * (ex.y - o.y), px_per_m * (ey.y - o.y), margin + px_per_m * o.y - 0.5, 0,
                                   0, 1);
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  const cv::Matx33d Rt(R(0, 0), R(0, 1), tvec[0], R(1, 0), R(1, 1), tvec[1], R(2, 0), R(2, 1), tvec[2]);
  const cv::Matx33d H = kK * Rt * tex_from_board.inv();
  // Warped at 4x then averaged down over 4x4 blocks (an area filter: no aliasing); a 4x pixel
  // x4 covers x4 / 4 - 3 / 8 in the final image.
  const cv::Matx33d S4(4, 0, 1.5, 0, 4, 1.5, 0, 0, 1);
  Scene s;
  cv::Mat big;
  cv::warpPerspective(texture, big, cv::Mat(S4 * H), cv::Size(4 * 1280, 4 * 720), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      128);
  cv::resize(big, s.image, cv::Size(1280, 720), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(s.image, s.image, cv::Size(0, 0), 0.5);
  if (std::getenv("MCL_DUMP_RIG_TARGET"))
    cv::imwrite(std::string(std::getenv("MCL_DUMP_RIG_TARGET")) + spec.to_string() + ".png", s.image);
  cv::projectPoints(spec.object_points(), rvec, tvec, kK, cv::noArray(), s.truth);
  return s;
}

struct Errors {
  double rms = 0, max = 0;
};
Errors errors(const TargetView& v, const Scene& s) {
  Errors e;
  for (size_t i = 0; i < v.ids.size(); ++i) {
    const double d = cv::norm(v.pixels[i] - s.truth.at(v.ids[i]));
    e.rms += d * d;
    e.max = std::max(e.max, d);
  }
  e.rms = v.ids.empty() ? 0 : std::sqrt(e.rms / v.ids.size());
  if (std::getenv("MCL_DUMP_RIG_TARGET")) {
    cv::Point2f mean(0, 0);
    for (size_t i = 0; i < v.ids.size(); ++i) mean += v.pixels[i] - s.truth.at(v.ids[i]);
    for (size_t i = 0; i < v.ids.size() && i < 4; ++i)
      std::printf("  id %d at (%.1f %.1f), truth of ids 0..3: (%.1f %.1f) (%.1f %.1f) (%.1f %.1f) (%.1f %.1f)\n",
                  v.ids[i], v.pixels[i].x, v.pixels[i].y, s.truth[0].x, s.truth[0].y, s.truth[1].x, s.truth[1].y,
                  s.truth[2].x, s.truth[2].y, s.truth[3].x, s.truth[3].y);
    std::printf("%zu corners, rms %.3f max %.3f, mean error (%.3f, %.3f) px\n", v.ids.size(), e.rms, e.max,
                mean.x / v.ids.size(), mean.y / v.ids.size());
  }
  return e;
}

// Paints grey everything on the left of the directed line p -> q (image coordinates, y down).
void hide_left_of(cv::Mat& image, cv::Point2f p, cv::Point2f q) {
  const cv::Point2f d = (q - p) / cv::norm(q - p), n(d.y, -d.x);  // n points to the left of p -> q
  const cv::Point2f a = p - 3000 * d, b = q + 3000 * d;
  std::vector<cv::Point> poly = {a, b, b + 3000 * n, a + 3000 * n};
  cv::fillConvexPoly(image, poly, cv::Scalar(128));
}

// A board tilted 25 degrees about x and 15 about y, 1.6 m away.
const cv::Vec3d kRvec(0.44, 0.26, 0.05);

}  // namespace

TEST(RigTarget, ParsesTheIssueSpecsAndRejectsBadOnes) {
  const auto c = TargetSpec::parse("chessboard:9x6:0.025");
  EXPECT_EQ(c.kind, TargetKind::chessboard);
  EXPECT_EQ(c.corner_count(), 54);
  const auto ch = TargetSpec::parse("charuco:8x6:0.06:0.045:DICT_4X4_1000:inverted");
  EXPECT_EQ(ch.corner_count(), 35);
  EXPECT_TRUE(ch.inverted);
  EXPECT_EQ(TargetSpec::parse(ch.to_string()).to_string(), ch.to_string());
  const auto a = TargetSpec::parse("aprilgrid:6x6:0.088:0.3");
  EXPECT_EQ(a.corner_count(), 144);
  // Kalibr's layout: tag 1 right of tag 0 by tag + gap, tag 6 above tag 0.
  EXPECT_NEAR(a.object_points()[4].x, 0.088 * 1.3, 1e-6);
  EXPECT_NEAR(a.object_points()[24].y, 0.088 * 1.3, 1e-6);
  for (const char* bad :
       {"chessboard:9x6", "chessboard:6x6:0.02", "chessboard:9y6:0.02", "charuco:5x4:0.04:0.05:DICT_4X4_50",
        "charuco:5x4:0.04:0.03:DICT_NOPE", "charuco:20x20:0.04:0.03:DICT_4X4_50", "aprilgrid:6x6:0.088:0.1",
        "aprilgrid:6x6:-1:0.3", "grid:1x1:1"})
    EXPECT_THROW(TargetSpec::parse(bad), std::invalid_argument) << bad;
}

TEST(RigTarget, ChessboardCornersMatchTheRenderedTruth) {
  const auto spec = TargetSpec::parse("chessboard:9x6:0.05");
  const Scene s = render_scene(spec, kRvec, {-0.2, -0.1, 1.6}, 1500);
  const auto v = TargetDetector(spec).detect(s.image);
  ASSERT_EQ(v.ids.size(), 54u);
  // Found without identity: either orientation, the same one for every corner.
  Errors e = errors(v, s);
  if (e.max > 2.0) {
    TargetView turned = v;
    for (auto& id : turned.ids) id = spec.rotated_ids()[id];
    e = errors(turned, s);
  }
  EXPECT_LT(e.rms, 0.1);
  EXPECT_LT(e.max, 0.25);
}

TEST(RigTarget, CharucoCornersMatchTheRenderedTruthWholeAndPartlyHidden) {
  for (const char* text : {"charuco:7x5:0.06:0.045:DICT_4X4_1000", "charuco:7x5:0.06:0.045:DICT_5X5_100:inverted"}) {
    const auto spec = TargetSpec::parse(text);
    Scene s = render_scene(spec, kRvec, {-0.2, -0.15, 1.6}, 1500);
    const TargetDetector detector(spec);
    const auto whole = detector.detect(s.image);
    EXPECT_EQ(whole.ids.size(), 24u) << text;
    const Errors e = errors(whole, s);
    EXPECT_LT(e.rms, 0.15) << text;
    EXPECT_LT(e.max, 0.4) << text;
    // Hide everything left of corner 2's column: only the corners right of it remain, still right.
    hide_left_of(s.image, (s.truth[19] + s.truth[20]) / 2, (s.truth[1] + s.truth[2]) / 2);
    const auto part = detector.detect(s.image);
    if (std::getenv("MCL_DUMP_RIG_TARGET"))
      cv::imwrite(std::string(std::getenv("MCL_DUMP_RIG_TARGET")) + "part.png", s.image);
    EXPECT_GE(part.ids.size(), 10u) << text;
    EXPECT_LT(part.ids.size(), 24u) << text;
    for (size_t i = 0; i < part.ids.size(); ++i) EXPECT_GE(part.ids[i] % 6, 2) << text << " id " << part.ids[i];
    EXPECT_LT(errors(part, s).max, 0.4) << text;
  }
}

TEST(RigTarget, AprilGridCornersMatchTheRenderedTruthWholeAndPartlyHidden) {
  const auto spec = TargetSpec::parse("aprilgrid:6x4:0.06:0.3");
  // Kalibr's board z points out of the printed side: seen from the front, turned about x.
  cv::Matx33d R;
  cv::Rodrigues(kRvec, R);
  cv::Vec3d rvec;
  cv::Rodrigues(R * cv::Matx33d(1, 0, 0, 0, -1, 0, 0, 0, -1), rvec);
  Scene s = render_scene(spec, rvec, {-0.2, 0.15, 1.5}, 1500);
  const TargetDetector detector(spec);
  const auto whole = detector.detect(s.image);
  EXPECT_EQ(whole.ids.size(), 96u);
  const Errors e = errors(whole, s);
  EXPECT_LT(e.rms, 0.3);
  EXPECT_LT(e.max, 0.8);
  // Hide the bottom tag row (tags 0..5, y up on the board: the image's lower part here).
  hide_left_of(s.image, (s.truth[22] + s.truth[45]) / 2, (s.truth[3] + s.truth[24]) / 2);
  const auto part = detector.detect(s.image);
  EXPECT_EQ(part.ids.size(), 72u);
  for (int id : part.ids) EXPECT_GE(id, 24);
  EXPECT_LT(errors(part, s).max, 0.8);
}

TEST(RigTarget, ChessboardPartlyHiddenGivesNoView) {
  const auto spec = TargetSpec::parse("chessboard:9x6:0.05");
  Scene s = render_scene(spec, kRvec, {-0.2, -0.1, 1.6}, 1500);
  hide_left_of(s.image, s.truth[49], s.truth[4]);
  EXPECT_TRUE(TargetDetector(spec).detect(s.image).empty());
}
