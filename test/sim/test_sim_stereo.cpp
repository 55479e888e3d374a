// The robot's stereo pair: truth depth is geometric, and an independent matcher (OpenCV SGBM) on
// the rendered rectified pair finds the disparity the truth depth implies (d = fx * b / Z).
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <vector>

namespace {

TEST(SimStereo, DepthIsGeometricAndSgbmFindsTheImpliedDisparity) {
  mcl::sim::LabParams cfg = mcl::sim::LabParams::default_lab();
  cfg.cameras.resize(1);  // the fixed cameras are not needed here
  cfg.render.supersampling = 1;
  const mcl::sim::Lab lab(cfg, 3);
  const double t = 0.0;  // on the first straight, heading +x towards the first box
  const auto f = lab.render_stereo(t);
  ASSERT_EQ(f.left_bgr.size(), cv::Size(640, 480));
  ASSERT_EQ(f.right_bgr.size(), cv::Size(640, 480));
  const double fx = f.left.K(0, 0), b = cfg.stereo.baseline_m;
  EXPECT_NEAR(f.right.P(0, 3), -fx * b, 1e-9);
  EXPECT_TRUE(f.left.validate().empty()) << f.left.validate();

  // A floor pixel: the bottom row centre sees the floor; its depth is where the ray meets z = 0.
  const int u = 320, v = 470;
  const Eigen::Vector3d ray((u - f.left.K(0, 2)) / fx, (v - f.left.K(1, 2)) / fx, 1.0);
  const Eigen::Vector3d d_map = f.T_map_left_optical.linear() * ray;
  const double z_expected = -f.T_map_left_optical.translation().z() / d_map.z();
  EXPECT_NEAR(f.left_depth_m.at<float>(v, u), z_expected, 1e-4);

  // The box ahead: at the image centre the depth is the distance to its near face along the axis.
  const auto& box = cfg.obstacles[0];
  const double centre_depth = f.left_depth_m.at<float>(240, 320);
  const double to_box_centre = box.centre_m.x() - f.T_map_left_optical.translation().x();
  EXPECT_LT(centre_depth, to_box_centre);
  EXPECT_GT(centre_depth, to_box_centre - 0.4);

  cv::Mat gl, gr, disp16;
  cv::cvtColor(f.left_bgr, gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(f.right_bgr, gr, cv::COLOR_BGR2GRAY);
  auto sgbm = cv::StereoSGBM::create(0, 64, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  sgbm->compute(gl, gr, disp16);
  std::vector<double> errors, signed_err;
  for (int y = 0; y < 480; y += 4) {
    for (int x = 80; x < 640; x += 4) {
      const double d = disp16.at<int16_t>(y, x) / 16.0;
      const double z = f.left_depth_m.at<float>(y, x);
      if (d <= 0.0 || !std::isfinite(z)) continue;
      errors.push_back(std::abs(d - fx * b / z));
      signed_err.push_back(d - fx * b / z);
    }
  }
  ASSERT_GT(errors.size(), 3000u) << "SGBM should match most of the textured floor and walls";
  std::sort(signed_err.begin(), signed_err.end());
  EXPECT_NEAR(signed_err[signed_err.size() / 2], 0.0, 0.25) << "no disparity bias";
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.5) << "median |SGBM - truth| disparity in px";
}

// A real pair's sensor noise is independent between the views. The sim's noise is one pre-drawn
// field cropped at a per-frame offset; two crops of it at offsets (dx, dy) apart used to make the
// noise a texture of its own that matches at disparity dx wherever the scene is uniform: sim_stereo
// read the wall's dark skirting at 0.8 m instead of 1.3 m at t = 3.7948 s (seed 1: crops 78 px, 2
// rows apart) and failed now and then. Measured as the correlation of the two views' noise (frame
// minus the same frame rendered without noise) at every shift the matcher searches.
TEST(SimStereo, TheTwoViewsNoiseIsUncorrelatedAtEveryDisparity) {
  mcl::sim::LabParams cfg = mcl::sim::LabParams::default_lab();
  cfg.cameras.resize(1);
  cfg.render.supersampling = 1;
  mcl::sim::LabParams clean_cfg = cfg;
  clean_cfg.render.noise_sigma = 0.0;
  const mcl::sim::Lab lab(cfg, 1), clean(clean_cfg, 1);
  for (const double t : {3.7948, 4.0704}) {  // the old crops were 78 and 56 px, 2 and 1 rows apart
    const auto f = lab.render_stereo(t, false), g = clean.render_stereo(t, false);
    cv::Mat nl, nr;
    auto noise_of = [](const cv::Mat& noisy, const cv::Mat& plain, cv::Mat& out) {
      cv::Mat a, b;
      cv::cvtColor(noisy, a, cv::COLOR_BGR2GRAY);
      cv::cvtColor(plain, b, cv::COLOR_BGR2GRAY);
      a.convertTo(a, CV_32F);
      b.convertTo(b, CV_32F);
      out = a - b;
    };
    noise_of(f.left_bgr, g.left_bgr, nl);
    noise_of(f.right_bgr, g.right_bgr, nr);
    double worst = 0;
    int worst_dx = 0, worst_dy = 0;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = 0; dx < 96; ++dx) {  // left pixel u matches right pixel u - dx
        const cv::Rect l(dx, std::max(0, dy), nl.cols - dx, nl.rows - std::abs(dy));
        const cv::Rect r(0, std::max(0, -dy), nl.cols - dx, nl.rows - std::abs(dy));
        cv::Scalar ml, sl, mr, sr;
        cv::meanStdDev(nl(l), ml, sl);
        cv::meanStdDev(nr(r), mr, sr);
        const double cov = cv::mean((nl(l) - ml[0]).mul(nr(r) - mr[0]))[0];
        const double rho = std::abs(cov / (sl[0] * sr[0]));
        if (rho > worst) worst = rho, worst_dx = dx, worst_dy = dy;
      }
    }
    // Independent noise over ~280k pixels: |rho| ~ 1/sqrt(n) = 0.002 at most a few times that.
    EXPECT_LT(worst, 0.03) << "t " << t << ": the views' noise correlates at disparity " << worst_dx << " px, "
                           << worst_dy << " rows";
  }
}

TEST(SimStereo, DisabledStereoIsALogicError) {
  mcl::sim::LabParams cfg = mcl::sim::LabParams::default_lab();
  cfg.cameras.resize(1);
  cfg.render.supersampling = 1;
  cfg.stereo.enabled = false;
  const mcl::sim::Lab lab(cfg, 3);
  EXPECT_THROW(lab.render_stereo(0.0), std::logic_error);
}

}  // namespace
