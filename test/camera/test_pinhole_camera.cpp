// PinholeCamera against OpenCV's own projectPoints/undistortPoints on random points and random
// distortions, and against the closed-form projections of seed 003, question 1.
#include "multicam_localization/camera/pinhole_camera.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <random>

using mcl::camera::Distortion;
using mcl::camera::DistortionModel;
using mcl::camera::PinholeCamera;

namespace {

struct RandomCamera {
  PinholeCamera camera;
  cv::Mat K, D;
};

RandomCamera random_camera(std::mt19937& rng, DistortionModel model) {
  std::uniform_real_distribution<double> f(600, 1400), c(-30, 30), k(-0.25, 0.25), p(-0.002, 0.002),
      k_small(-0.05, 0.05);
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = f(rng);
  K(1, 1) = K(0, 0) * (1 + 0.02 * k(rng));
  K(0, 2) = 640 + c(rng);
  K(1, 2) = 360 + c(rng);
  std::vector<double> d = {k(rng), k_small(rng), p(rng), p(rng), k_small(rng)};
  if (model == DistortionModel::kRationalPolynomial) {
    d.push_back(k(rng) * 0.5);
    d.push_back(k_small(rng));
    d.push_back(k_small(rng));
  }
  RandomCamera out{PinholeCamera(K, Distortion::from_vector(model, d), 1280, 720), cv::Mat(3, 3, CV_64F),
                   cv::Mat(d, true)};
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) out.K.at<double>(r, col) = K(r, col);
  return out;
}

void check_against_opencv(DistortionModel model, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.45, 0.45), z(0.5, 10);
  for (int trial = 0; trial < 50; ++trial) {
    const auto cam = random_camera(rng, model);
    std::vector<cv::Point3d> points;
    for (int i = 0; i < 40; ++i) {
      const double depth = z(rng);
      points.emplace_back(xy(rng) * depth, xy(rng) * depth * 0.6, depth);
    }
    std::vector<cv::Point2d> cv_pixels;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.K, cam.D, cv_pixels);
    // OpenCV's undistortPoints iterates a fixed-point scheme; give it enough iterations to
    // converge so both sides compute the same exact inverse.
    std::vector<cv::Point2d> cv_normalized;
    cv::undistortPoints(cv_pixels, cv_normalized, cam.K, cam.D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-15));
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d p(points[i].x, points[i].y, points[i].z);
      const auto uv = cam.camera.project(p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), cv_pixels[i].x, 1e-9);
      EXPECT_NEAR(uv->y(), cv_pixels[i].y, 1e-9);
      const auto xy_n = cam.camera.undistort_pixel(*uv);
      ASSERT_TRUE(xy_n.has_value()) << "trial " << trial << " point " << i;
      EXPECT_NEAR(xy_n->x(), cv_normalized[i].x, 1e-9);
      EXPECT_NEAR(xy_n->y(), cv_normalized[i].y, 1e-9);
      // And the exact inverse of the projection: the ray through the original point.
      EXPECT_NEAR(xy_n->x(), p.x() / p.z(), 1e-9);
      EXPECT_NEAR(xy_n->y(), p.y() / p.z(), 1e-9);
    }
  }
}

}  // namespace

TEST(PinholeCamera, PlumbBobMatchesOpenCV) { check_against_opencv(DistortionModel::kPlumbBob, 1); }
TEST(PinholeCamera, RationalPolynomialMatchesOpenCV) { check_against_opencv(DistortionModel::kRationalPolynomial, 2); }

TEST(PinholeCamera, ProjectJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  const auto cam = random_camera(rng, DistortionModel::kRationalPolynomial);
  const Eigen::Vector3d p(0.4, -0.3, 2.5);
  const auto J = cam.camera.project_jacobian(p);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    dp[k] = 1e-6;
    const Eigen::Vector2d numeric = (*cam.camera.project(p + dp) - *cam.camera.project(p - dp)) / 2e-6;
    EXPECT_NEAR(J(0, k), numeric.x(), 1e-4 * std::max(1.0, std::abs(numeric.x())));
    EXPECT_NEAR(J(1, k), numeric.y(), 1e-4 * std::max(1.0, std::abs(numeric.y())));
  }
}

TEST(PinholeCamera, PointsBehindTheCameraDoNotProject) {
  const PinholeCamera cam(Eigen::Matrix3d::Identity(), Distortion{}, 100, 100);
  EXPECT_FALSE(cam.project({0, 0, -1}).has_value());
  EXPECT_FALSE(cam.project({0, 0, 0}).has_value());
  EXPECT_FALSE(cam.project({NAN, 0, 1}).has_value());
}

TEST(PinholeCamera, RejectsMalformedCameraMatrix) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = -1;
  EXPECT_THROW(PinholeCamera(K, Distortion{}, 10, 10), std::invalid_argument);
  EXPECT_THROW(Distortion::from_vector({1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(mcl::camera::distortion_model_from_name("equidistant_typo"), std::invalid_argument);
}

// Seed 003 question 1(a): Rx(120 deg), T = [2 3 8], f = 1.2, points of Table 1(a), ideal camera
// (u = f X/Z, v = f Y/Z). Closed form: a point (X, 0, 0) maps to (X + 2, 3, 8); a point (0, Y, 0)
// maps to (2, 3 + Y cos120, 8 + Y sin120).
TEST(Seed003, CameraModelTable1a) {
  const double f = 1.2;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = f;
  const PinholeCamera cam(K, Distortion{}, 0, 0);
  const Eigen::Matrix3d R = mcl::geometry::rotation_x(120.0 * M_PI / 180.0);
  const Eigen::Vector3d T(2, 3, 8);
  const double xs[10] = {2, 1, 0, -1, -2, 0, 0, 0, 0, 0};
  const double ys[10] = {0, 0, 0, 0, 0, 2, 1, 0, -1, -2};
  for (int i = 0; i < 10; ++i) {
    const auto uv = cam.project(R * Eigen::Vector3d(xs[i], ys[i], 0) + T);
    ASSERT_TRUE(uv.has_value());
    const double Xc = xs[i] + 2, Yc = 3 + ys[i] * std::cos(2 * M_PI / 3), Zc = 8 + ys[i] * std::sin(2 * M_PI / 3);
    EXPECT_NEAR(uv->x(), f * Xc / Zc, 1e-12) << "point " << i;
    EXPECT_NEAR(uv->y(), f * Yc / Zc, 1e-12) << "point " << i;
  }
  // Spot values worked by hand: (2,0,0) -> u = 1.2*4/8 = 0.6, v = 1.2*3/8 = 0.45.
  const auto first = cam.project(R * Eigen::Vector3d(2, 0, 0) + T);
  EXPECT_NEAR(first->x(), 0.6, 1e-12);
  EXPECT_NEAR(first->y(), 0.45, 1e-12);
}

// Seed 003 question 1(c): two parallel cameras Rx(180 deg), T = [+-2 3 8], f = 1.2. Depth from
// disparity Z = b f / d, with b = 4, must equal the point's true depth 8 - Zw.
TEST(Seed003, StereoDepthTable1b) {
  const double f = 1.2, b = 4.0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = f;
  const PinholeCamera cam(K, Distortion{}, 0, 0);
  const Eigen::Matrix3d R = mcl::geometry::rotation_x(M_PI);
  const double ys[10] = {2, 1, 0, -1, -2, 0, 0, 0, 0, 0};
  const double zs[10] = {0, 0, 0, 0, 0, 2, 1, 0, -1, -2};
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d pw(0, ys[i], zs[i]);
    const auto uv1 = cam.project(R * pw + Eigen::Vector3d(2, 3, 8));
    const auto uv2 = cam.project(R * pw + Eigen::Vector3d(-2, 3, 8));
    ASSERT_TRUE(uv1 && uv2);
    const double d = uv1->x() - uv2->x();
    EXPECT_NEAR(b * f / d, 8.0 - zs[i], 1e-12) << "point " << i;
    EXPECT_NEAR(uv1->y(), uv2->y(), 1e-15);  // parallel cameras: same row
  }
}
