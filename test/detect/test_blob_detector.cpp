// BlobDetector on synthetic images rendered here with known centroids.
#include "multicam_localization/detect/blob_detector.hpp"
#include "render.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <random>

using mcl::detect::BlobDetector;
using mcl::detect::BlobDetectorParams;
using mcl::detect::ColourClass;
namespace render = mcl::detect::test;

namespace {

const cv::Vec3b kOrange(0, 140, 255);  // hue ~16
const cv::Vec3b kBlue(255, 80, 0);     // hue ~109
const cv::Vec3b kRed(30, 20, 220);     // hue ~178: its range wraps through 0
const cv::Scalar kGrey(120, 120, 120);

ColourClass orange() { return {0, "orange", 5, 25, 100, 255, 80, 255}; }
ColourClass blue() { return {1, "blue", 100, 120, 100, 255, 80, 255}; }
ColourClass red() { return {2, "red", 170, 8, 100, 255, 80, 255}; }

BlobDetectorParams params(std::vector<ColourClass> classes) {
  BlobDetectorParams p;
  p.classes = std::move(classes);
  return p;
}

cv::Mat background(cv::Size size = {640, 480}) { return cv::Mat(size, CV_8UC3, kGrey); }

}  // namespace

TEST(BlobDetector, SubpixelCentroidOfOneDisc) {
  cv::Mat img = background();
  render::paint_disc(img, 200.37, 140.81, 12.0, kOrange);
  const auto set = BlobDetector(params({orange()})).detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  const auto& o = set.observations[0];
  EXPECT_EQ(o.label, 0);
  EXPECT_EQ(o.class_name, "orange");
  EXPECT_NEAR(o.pixel.x(), 200.37, 0.05);
  EXPECT_NEAR(o.pixel.y(), 140.81, 0.05);
  EXPECT_NEAR(o.area_px2, M_PI * 144, 0.1 * M_PI * 144);
  EXPECT_GT(o.score, 0.9);
  EXPECT_GT(o.covariance_px2(0, 0), 0);
  EXPECT_EQ(set.detector, "blob");
  EXPECT_EQ(set.image_width, 640);
  EXPECT_EQ(set.image_height, 480);
}

TEST(BlobDetector, SeveralClassesAtOnceIncludingHueWrapAround) {
  cv::Mat img = background();
  render::paint_disc(img, 100.2, 100.7, 10, kOrange);
  render::paint_disc(img, 300.6, 200.1, 9, kBlue);
  render::paint_disc(img, 500.4, 300.3, 11, kRed);
  render::paint_disc(img, 400.5, 400.5, 8, kOrange);
  const auto set = BlobDetector(params({orange(), blue(), red()})).detect(img);
  ASSERT_EQ(set.observations.size(), 4u);
  // Sorted by label, then y.
  EXPECT_EQ(set.observations[0].class_name, "orange");
  EXPECT_NEAR(set.observations[0].pixel.x(), 100.2, 0.05);
  EXPECT_EQ(set.observations[1].class_name, "orange");
  EXPECT_NEAR(set.observations[1].pixel.y(), 400.5, 0.05);
  EXPECT_EQ(set.observations[2].class_name, "blue");
  EXPECT_EQ(set.observations[2].label, 1);
  EXPECT_NEAR(set.observations[2].pixel.x(), 300.6, 0.05);
  EXPECT_EQ(set.observations[3].class_name, "red");
  EXPECT_EQ(set.observations[3].label, 2);
  EXPECT_NEAR(set.observations[3].pixel.x(), 500.4, 0.05);
  EXPECT_NEAR(set.observations[3].pixel.y(), 300.3, 0.05);
  // The red disc's hue (178) is only reached through the wrap: the range 0..8 alone misses it.
  const auto none = BlobDetector(params({{2, "red_low_only", 0, 8, 100, 255, 80, 255}})).detect(img);
  EXPECT_TRUE(none.observations.empty());
}

TEST(BlobDetector, CircularityRejectsSquaresAndEllipses) {
  cv::Mat img = background();
  render::paint_disc(img, 100, 100, 12, kOrange);
  render::paint_square(img, 300, 100, 11, kOrange);            // score ~0.83
  render::paint_ellipse(img, 500, 100, 20, 10, 0.3, kOrange);  // 2:1, score ~0.67
  auto p = params({orange()});
  p.circularity_min = 0.9;
  auto set = BlobDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  EXPECT_NEAR(set.observations[0].pixel.x(), 100, 0.05);
  p.circularity_min = 0.78;
  set = BlobDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), 2u);
  auto at_x = [&](double x) {  // the one blob centred near x (y is 100 for all three)
    for (const auto& o : set.observations)
      if (std::abs(o.pixel.x() - x) < 2) return o;
    ADD_FAILURE() << "no blob at x = " << x;
    return mcl::detect::Observation{};
  };
  EXPECT_NEAR(at_x(300).score, 0.83, 0.03);  // the square
  p.circularity_min = 0.0;
  set = BlobDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), 3u);
  EXPECT_NEAR(at_x(500).score, 0.67, 0.04);  // the ellipse (IoU with the equal-area disc)
}

TEST(BlobDetector, MinAndMaxArea) {
  cv::Mat img = background();
  render::paint_disc(img, 100, 100, 3, kOrange);   // ~28 px^2
  render::paint_disc(img, 300, 100, 10, kOrange);  // ~314 px^2
  render::paint_disc(img, 500, 100, 30, kOrange);  // ~2827 px^2
  auto p = params({orange()});
  p.min_area_px2 = 50;
  p.max_area_px2 = 1000;
  const auto set = BlobDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  EXPECT_NEAR(set.observations[0].pixel.x(), 300, 0.05);
}

TEST(BlobDetector, RefinementDropsOffColourPixelsInTheRoughRange) {
  // A disc of hue 16 with an attached smaller patch of hue ~24: both pass the rough range 5..25, but
  // the patch lies > 2 standard deviations from the component's mean hue and is removed.
  cv::Mat img = background();
  render::paint_disc(img, 200.0, 200.0, 14, kOrange);
  render::paint_disc(img, 216.0, 200.0, 5, cv::Vec3b(0, 205, 255));  // hue ~24, overlaps the rim
  auto p = params({orange()});
  p.circularity_min = 0.5;
  const auto refined = BlobDetector(p).detect(img);
  p.z = 0;  // refinement off
  const auto rough = BlobDetector(p).detect(img);
  ASSERT_EQ(refined.observations.size(), 1u);
  ASSERT_EQ(rough.observations.size(), 1u);
  // The patch pulls the rough centroid right by ~1 px; the refined one stays within ~0.3 px (the
  // overlap region is removed from the disc too).
  EXPECT_GT(rough.observations[0].pixel.x() - 200.0, 0.6);
  EXPECT_LT(std::abs(refined.observations[0].pixel.x() - 200.0), 0.35);
  EXPECT_NEAR(refined.observations[0].pixel.y(), 200.0, 0.05);
}

TEST(BlobDetector, RoisAndDuplicateMerging) {
  cv::Mat img = background();
  render::paint_disc(img, 100.3, 100.6, 10, kOrange);
  render::paint_disc(img, 400.0, 300.0, 10, kOrange);
  auto p = params({orange()});
  // Two overlapping ROIs around the first disc: it is found in both and merged; the second disc is
  // outside every ROI.
  p.rois = {cv::Rect(60, 60, 80, 80), cv::Rect(70, 50, 90, 90)};
  const auto set = BlobDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  EXPECT_NEAR(set.observations[0].pixel.x(), 100.3, 0.05);
  EXPECT_NEAR(set.observations[0].pixel.y(), 100.6, 0.05);
  // Merge distance 0: the two copies stay separate.
  p.merge_distance_px = 0;
  EXPECT_EQ(BlobDetector(p).detect(img).observations.size(), 2u);
}

TEST(BlobDetector, NearbyPiecesOfOnePointAreMergedIntoTheirMiddle) {
  // Two pieces 8 px apart (a point split by a glare line, say): one point at their middle.
  cv::Mat img2 = background();
  render::paint_disc(img2, 200.0, 200.0, 3, kOrange);
  render::paint_disc(img2, 208.0, 200.0, 3, kOrange);
  auto p = params({orange()});
  p.min_area_px2 = 10;
  p.merge_distance_px = 10;
  const auto set = BlobDetector(p).detect(img2);
  ASSERT_EQ(set.observations.size(), 1u);
  EXPECT_NEAR(set.observations[0].pixel.x(), 204.0, 0.05);
  p.merge_distance_px = 5;
  EXPECT_EQ(BlobDetector(p).detect(img2).observations.size(), 2u);
}

TEST(BlobDetector, HalfResolutionReportsFullResolutionPixels) {
  // Downscaling by 2 puts reduced pixel i at full-resolution 2i + 0.5: forgetting that offset would
  // cost 0.5 px on both axes.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double max_err = 0;
  Eigen::Vector2d mean_err = Eigen::Vector2d::Zero();
  for (int k = 0; k < 20; ++k) {
    cv::Mat img = background({1280, 720});
    const double x = 200 + 800 * u(rng), y = 100 + 500 * u(rng);
    render::paint_disc(img, x, y, 14, kOrange);
    auto p = params({orange()});
    p.half_resolution = true;
    const auto set = BlobDetector(p).detect(img);
    ASSERT_EQ(set.observations.size(), 1u);
    max_err = std::max(max_err, (set.observations[0].pixel - Eigen::Vector2d(x, y)).norm());
    mean_err += (set.observations[0].pixel - Eigen::Vector2d(x, y)) / 20.0;
    EXPECT_NEAR(set.observations[0].area_px2, M_PI * 196, 0.15 * M_PI * 196);
  }
  EXPECT_LT(mean_err.norm(), 0.08);  // the offset forgotten: 0.71
  EXPECT_LT(max_err, 0.4);
}

TEST(BlobDetector, ReducedInputFromAScaledDecode) {
  // detect_reduced with factor 2 on an image that was reduced outside (as a 1/2 JPEG decode does).
  cv::Mat img = background({1280, 720});
  render::paint_disc(img, 640.3, 360.9, 16, kOrange);
  cv::Mat half;
  cv::resize(img, half, cv::Size(640, 360), 0, 0, cv::INTER_AREA);
  const auto set = BlobDetector(params({orange()})).detect_reduced(half, 2, img.size());
  ASSERT_EQ(set.observations.size(), 1u);
  EXPECT_NEAR(set.observations[0].pixel.x(), 640.3, 0.15);
  EXPECT_NEAR(set.observations[0].pixel.y(), 360.9, 0.15);
  EXPECT_EQ(set.image_width, 1280);
}

// The covariance model against the empirical scatter of the centroid error over random sub-pixel
// positions: pixel quantization alone (noise-free render, edge_sigma_px = 0), then with image noise
// and JPEG compression (where edge_sigma_px stands for the boundary jitter they cause).
namespace {
struct Scatter {
  Eigen::Matrix2d empirical = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d predicted = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
};
Scatter centroid_scatter(double radius, double noise_sigma, int jpeg_quality, double edge_sigma_px, int n,
                         bool edge_refinement = true) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  auto p = params({orange()});
  p.edge_sigma_px = edge_sigma_px;
  p.edge_refinement = edge_refinement;
  p.circularity_min = 0.5;
  const BlobDetector detector(p);
  std::vector<Eigen::Vector2d> errors;
  Scatter s;
  for (int k = 0; k < n; ++k) {
    // Positions spread over a 16 px JPEG macroblock so its grid phase averages out.
    cv::Mat img = background({128, 128});
    const double x = 56 + 16 * u(rng), y = 56 + 16 * u(rng);
    render::paint_disc(img, x, y, radius, kOrange);
    if (noise_sigma > 0) {
      cv::Mat n16;
      img.convertTo(n16, CV_16SC3);
      for (auto it = n16.begin<cv::Vec3s>(); it != n16.end<cv::Vec3s>(); ++it)
        for (int c = 0; c < 3; ++c) (*it)[c] = static_cast<short>((*it)[c] + std::lround(noise(rng)));
      n16.convertTo(img, CV_8UC3);
    }
    if (jpeg_quality > 0) {
      std::vector<uchar> buf;
      cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
      img = cv::imdecode(buf, cv::IMREAD_COLOR);
    }
    const auto set = detector.detect(img);
    if (set.observations.size() != 1) continue;
    errors.push_back(set.observations[0].pixel - Eigen::Vector2d(x, y));
    s.predicted += set.observations[0].covariance_px2;
  }
  EXPECT_GT(errors.size(), 0.95 * n);
  for (const auto& e : errors) s.bias += e;
  s.bias /= errors.size();
  for (const auto& e : errors) s.empirical += (e - s.bias) * (e - s.bias).transpose();
  s.empirical /= (errors.size() - 1);
  s.predicted /= errors.size();
  return s;
}
}  // namespace

TEST(BlobDetector, CovarianceModelMatchesQuantizationScatter) {
  // The mask centroid (edge refinement off): pixel quantization is all its error on a clean render.
  for (double r : {5.0, 10.0, 20.0}) {
    const Scatter s = centroid_scatter(r, 0.0, 0, 0.0, 300, false);
    const double ratio = s.empirical.trace() / s.predicted.trace();
    std::printf(
        "radius %.0f px, noise-free, mask centroid: empirical sd %.4f px, predicted sd %.4f px, ratio of variances "
        "%.2f\n",
        r, std::sqrt(s.empirical.trace() / 2), std::sqrt(s.predicted.trace() / 2), ratio);
    EXPECT_GT(ratio, 0.5) << "radius " << r;
    EXPECT_LT(ratio, 2.0) << "radius " << r;
    EXPECT_LT(s.bias.norm(), 0.02);
  }
}

TEST(BlobDetector, EdgeRefinementRemovesPixelQuantization) {
  // The unmixed edge is located sub-pixel: on a clean anti-aliased render the centroid is exact to
  // a few thousandths of a pixel, ~20x better than the mask's moments (sd 0.05 px at r = 10).
  for (double r : {10.0, 20.0}) {
    const Scatter s = centroid_scatter(r, 0.0, 0, 0.0, 100);
    const double sd = std::sqrt(s.empirical.trace() / 2);
    std::printf("radius %.0f px, noise-free, edge refinement: sd %.4f px, bias %.4f px\n", r, sd, s.bias.norm());
    EXPECT_LT(sd, 0.01) << "radius " << r;
    EXPECT_LT(s.bias.norm(), 0.01) << "radius " << r;
  }
}

TEST(BlobDetector, CovarianceModelWithNoiseAndJpeg) {
  // edge_sigma_px values documented in blob_detector.hpp, fitted at radius 10 px (noise sd 3 grey
  // levels, 4:2:0 JPEG); the model must then predict the scatter at other radii.
  struct Fit {
    int quality;
    double sigma;
    bool refined;
  };
  const std::vector<Fit> fitted = {{90, 0.21, true}, {10, 2.7, true}, {90, 0.55, false}, {10, 3.4, false}};
  for (const auto& [q, sigma, refined] : fitted)
    for (double r : {6.0, 16.0}) {
      const Scatter s = centroid_scatter(r, 3.0, q, sigma, 150, refined);
      const double ratio = s.empirical.trace() / s.predicted.trace();
      std::printf(
          "radius %.0f px, noise 3, JPEG q%d, %s, edge_sigma %.2f: empirical sd %.3f px, predicted %.3f px, "
          "variance ratio %.2f, bias (%.3f, %.3f)\n",
          r, q, refined ? "edge refinement" : "mask centroid", sigma, std::sqrt(s.empirical.trace() / 2),
          std::sqrt(s.predicted.trace() / 2), ratio, s.bias.x(), s.bias.y());
      EXPECT_GT(ratio, 0.5) << "q " << q << " r " << r;
      EXPECT_LT(ratio, 2.0) << "q " << q << " r " << r;
      EXPECT_LT(s.bias.norm(), 0.1);
    }
}

TEST(BlobDetector, BadInputAndParametersAreRejectedWithReasons) {
  EXPECT_THROW(BlobDetector(BlobDetectorParams{}), std::invalid_argument);  // no class
  auto p = params({orange()});
  p.classes[0].hue_max = 200;
  EXPECT_THROW(BlobDetector{p}, std::invalid_argument);
  p = params({orange()});
  p.circularity_min = 1.5;
  EXPECT_THROW(BlobDetector{p}, std::invalid_argument);
  p = params({orange()});
  p.rois = {cv::Rect(0, 0, 0, 10)};
  EXPECT_THROW(BlobDetector{p}, std::invalid_argument);
  const BlobDetector d(params({orange()}));
  EXPECT_THROW(d.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(d.detect(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  // Nothing of the colour: an empty set, not an error.
  EXPECT_TRUE(d.detect(background()).observations.empty());
}

TEST(BlobDetector, CentroidCovarianceOfADiscIsVOverPiR) {
  // Closed form of the model for a disc: v / (pi r) per axis, no correlation (on the 8-connected
  // boundary chain findContours gives, whose length exceeds 2 pi r by a few per cent).
  const double r = 30;
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8U);
  cv::circle(mask, cv::Point(50, 50), static_cast<int>(r), cv::Scalar(255), cv::FILLED);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  ASSERT_EQ(contours.size(), 1u);
  const double area = cv::countNonZero(mask);
  const auto cov = mcl::detect::centroid_covariance(contours[0], Eigen::Vector2d(50, 50), area, 0.5);
  const double expected = (1.0 / 12 + 0.25) / (M_PI * r);
  EXPECT_NEAR(cov(0, 0), expected, 0.1 * expected);
  EXPECT_NEAR(cov(1, 1), expected, 0.1 * expected);
  EXPECT_NEAR(cov(0, 1), 0.0, 0.01 * expected);
}

#include "multicam_localization/ingest/jpeg_codec.hpp"

TEST(BlobDetector, HalfScaledJpegDecodeKeepsFullResolutionCoordinates) {
  // The node's image_raw/compressed path: TurboJPEG's 1/2 decode (inside the IDCT) averages 2x2
  // blocks like INTER_AREA, so detect_reduced(factor 2) must land on the truth.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  mcl::ingest::JpegEncoder enc;
  mcl::ingest::JpegDecoder dec;
  mcl::ingest::DecodeOptions half;
  half.scale_denominator = 2;
  const BlobDetector detector(params({orange()}));
  Eigen::Vector2d mean_err = Eigen::Vector2d::Zero();
  const int n = 16;
  for (int k = 0; k < n; ++k) {
    cv::Mat img = background({1280, 720});
    const Eigen::Vector2d truth(300 + 600 * u(rng), 150 + 400 * u(rng));
    render::paint_disc(img, truth.x(), truth.y(), 14, kOrange);
    const cv::Mat reduced = dec.decode(enc.encode(img, 95), half);
    ASSERT_EQ(reduced.cols, 640);
    const auto set = detector.detect_reduced(reduced, 2, img.size());
    ASSERT_EQ(set.observations.size(), 1u);
    EXPECT_LT((set.observations[0].pixel - truth).norm(), 0.5);
    mean_err += (set.observations[0].pixel - truth) / n;
  }
  EXPECT_LT(mean_err.norm(), 0.12);  // the half-pixel offset forgotten: 0.71
}

TEST(BlobDetector, BlobsCutOffByTheImageOrRoiBorderAreDropped) {
  // A disc whose top third lies outside the image: the visible part's centroid sits ~3 px below
  // the true centre (the bias the border rule removes), a disc 2 px inside the border is whole.
  const double r = 12.0;
  cv::Mat img = background();
  render::paint_disc(img, 300.3, 4.0, r, kOrange);            // cut off at y = 0
  render::paint_disc(img, 100.6, 240.2, r, kOrange);          // whole
  render::paint_disc(img, 640 - r - 2.0, 300.4, r, kOrange);  // whole, 2 px from the right border
  const auto set = BlobDetector(params({orange()})).detect(img);
  ASSERT_EQ(set.observations.size(), 2u);
  for (const auto& o : set.observations) EXPECT_GT(o.pixel.y(), 200.0) << "the cut-off disc was kept";

  auto keep = params({orange()});
  keep.reject_truncated = false;
  const auto all = BlobDetector(keep).detect(img);
  ASSERT_EQ(all.observations.size(), 3u);
  const auto& cut = all.observations[0];  // sorted by y
  EXPECT_NEAR(cut.pixel.x(), 300.3, 0.3);
  EXPECT_GT(cut.pixel.y() - 4.0, 1.5) << "a cut-off centroid moves inwards";

  // The same rule at a ROI's border: the whole disc at (100.6, 240.2) cut by a ROI ending at x = 100.
  auto roi = params({orange()});
  roi.rois = {cv::Rect(0, 150, 100, 200)};
  EXPECT_TRUE(BlobDetector(roi).detect(img).observations.empty());
}
