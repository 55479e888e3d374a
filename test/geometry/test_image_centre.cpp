// Image-ellipse centres of spheres and circles (geometry::sphere_centroid_offset_px and
// circle_centroid_offset_px) against a closed form and against the BlobDetector centroid of
// ray-cast renders; prints the bias table for the lab's targets.
#include "../detect/render.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/geometry/triangulation.hpp"

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include <cmath>

namespace render = mcl::detect::test;

namespace {

mcl::camera::PinholeCamera ideal(const Eigen::Matrix3d& K) {
  return mcl::camera::PinholeCamera(K, mcl::camera::Distortion{}, 1280, 720);
}

Eigen::Vector2d project(const Eigen::Matrix3d& K, const Eigen::Vector3d& p) { return (K * p).hnormalized(); }

// Pixel of the image ellipse's centre through the ideal pinhole K.
Eigen::Vector2d sphere_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& c, double r) {
  return project(K, c) + mcl::geometry::sphere_centroid_offset_px(ideal(K), c, r);
}
Eigen::Vector2d circle_image_centre(const Eigen::Matrix3d& K, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                                    double r) {
  return project(K, c) + mcl::geometry::circle_centroid_offset_px(ideal(K), c, n, r);
}

Eigen::Matrix3d lab_K() {
  Eigen::Matrix3d K;
  K << 1255, 0, 639.5, 0, 1255, 359.5, 0, 0, 1;
  return K;
}

mcl::detect::BlobDetector orange_detector() {
  mcl::detect::BlobDetectorParams p;
  p.classes = {{0, "orange", 5, 25, 100, 255, 60, 255}};
  p.circularity_min = 0.5;
  return mcl::detect::BlobDetector(p);
}

}  // namespace

TEST(ImageCentre, SphereMatchesTheTangentConeClosedForm) {
  // Sphere at off-axis angle theta (in the x-z plane), half-angle alpha = asin(r / d): the ellipse's
  // major axis ends at f tan(theta -+ alpha), its centre is their midpoint.
  const double f = 1000, r = 0.2;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = f;
  for (double theta_deg : {0.0, 10.0, 25.0, 40.0})
    for (double d : {1.0, 3.0}) {
      const double th = theta_deg * M_PI / 180, a = std::asin(r / d);
      const Eigen::Vector3d c(d * std::sin(th), 0, d * std::cos(th));
      const Eigen::Vector2d e = sphere_image_centre(K, c, r);
      EXPECT_NEAR(e.x(), f * (std::tan(th + a) + std::tan(th - a)) / 2, 1e-6);
      EXPECT_NEAR(e.y(), 0.0, 1e-9);
    }
  // Undefined (the camera inside the sphere): no offset.
  EXPECT_EQ(mcl::geometry::sphere_centroid_offset_px(ideal(K), Eigen::Vector3d(0, 0, 0.1), 0.2),
            Eigen::Vector2d::Zero());
}

TEST(ImageCentre, RenderedSphereCentroidIsTheEllipseCentreNotTheProjectedCentre) {
  // A big sphere far off-axis so the bias is large (~2 px): the blob centroid must follow the
  // ellipse centre, not the projection of the sphere's centre.
  const Eigen::Matrix3d K = lab_K(), Kinv = K.inverse();
  const double r = 0.12;
  const Eigen::Vector3d c(0.8, 0.35, 2.0);
  cv::Mat img(720, 1280, CV_8UC3, cv::Scalar(120, 120, 120));
  const Eigen::Vector2d proj = project(K, c);
  const double c2 = c.squaredNorm() - r * r;
  render::paint(
      img,
      [&](double x, double y) {
        const Eigen::Vector3d v = Kinv * Eigen::Vector3d(x, y, 1);
        const double vc = v.dot(c);
        return vc > 0 && vc * vc >= v.squaredNorm() * c2;
      },
      cv::Vec3b(0, 110, 255), static_cast<int>(proj.x() - 140), static_cast<int>(proj.y() - 140),
      static_cast<int>(proj.x() + 140), static_cast<int>(proj.y() + 140), 4);
  const auto set = orange_detector().detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  const Eigen::Vector2d centroid = set.observations[0].pixel, ellipse = sphere_image_centre(K, c, r);
  std::printf(
      "sphere r %.2f m at (%.2f %.2f %.2f): centroid - projected centre = (%.2f, %.2f) px, centroid - "
      "ellipse centre = (%.3f, %.3f) px\n",
      r, c.x(), c.y(), c.z(), centroid.x() - proj.x(), centroid.y() - proj.y(), centroid.x() - ellipse.x(),
      centroid.y() - ellipse.y());
  EXPECT_GT((centroid - proj).norm(), 1.5);
  EXPECT_LT((centroid - ellipse).norm(), 0.05);
}

TEST(ImageCentre, RenderedTiltedCircleCentroidIsTheEllipseCentre) {
  // A floor disc seen obliquely (reference points): the ellipse centre shifts towards the far side.
  const Eigen::Matrix3d K = lab_K(), Kinv = K.inverse();
  const double r = 0.12;
  const Eigen::Vector3d c(-0.4, 0.3, 1.6), n = Eigen::Vector3d(0, -1, -0.6).normalized();
  cv::Mat img(720, 1280, CV_8UC3, cv::Scalar(120, 120, 120));
  const Eigen::Vector2d proj = project(K, c);
  render::paint(
      img,
      [&](double x, double y) {
        const Eigen::Vector3d v = Kinv * Eigen::Vector3d(x, y, 1);
        const double t = n.dot(c) / n.dot(v);
        return t > 0 && (t * v - c).norm() <= r;
      },
      cv::Vec3b(0, 110, 255), static_cast<int>(proj.x() - 160), static_cast<int>(proj.y() - 160),
      static_cast<int>(proj.x() + 160), static_cast<int>(proj.y() + 160), 4);
  const auto set = orange_detector().detect(img);
  ASSERT_EQ(set.observations.size(), 1u);
  const Eigen::Vector2d centroid = set.observations[0].pixel, ellipse = circle_image_centre(K, c, n, r);
  std::printf(
      "tilted circle r %.2f m: centroid - projected centre = (%.2f, %.2f) px, centroid - ellipse centre = "
      "(%.3f, %.3f) px\n",
      r, centroid.x() - proj.x(), centroid.y() - proj.y(), centroid.x() - ellipse.x(), centroid.y() - ellipse.y());
  EXPECT_GT((centroid - proj).norm(), 1.0);
  EXPECT_LT((centroid - ellipse).norm(), 0.05);
}

TEST(ImageCentre, BiasTableForTheLabTargets) {
  // The sim's and the lab's geometry: f = 1255 px; the head is a 0.06 m sphere, the reference
  // points 0.04 m discs on the floor, cameras ~2.5 m high. Bias = ellipse centre - projection.
  const Eigen::Matrix3d K = lab_K();
  std::printf("sphere r 0.06 m, |bias| px (rows: distance m; columns: off-axis angle 0/10/20/30/40 deg)\n");
  double worst = 0;
  for (double d : {2.0, 4.0, 6.0, 8.0}) {
    std::printf("  d %.0f:", d);
    for (double deg : {0.0, 10.0, 20.0, 30.0, 40.0}) {
      const double th = deg * M_PI / 180;
      const Eigen::Vector3d c(d * std::sin(th), 0, d * std::cos(th));
      const double b = (sphere_image_centre(K, c, 0.06) - project(K, c)).norm();
      // The small-sphere approximation f tan(theta) (r/d)^2 / cos^2(theta).
      const double approx = 1255 * std::tan(th) * std::pow(0.06 / d, 2) / std::pow(std::cos(th), 2);
      EXPECT_NEAR(b, approx, 0.02 * approx + 1e-9);
      worst = std::max(worst, b);
      std::printf(" %.4f", b);
    }
    std::printf("\n");
  }
  EXPECT_LT(worst, 2.0);  // 1.6 px at 2 m and 40 deg off-axis
  // Floor disc seen from a camera 2.5 m up, looking down 30 deg, target 3 m ahead on the floor.
  const double tilt = 30 * M_PI / 180;
  const Eigen::Matrix3d R_camera_map =
      (Eigen::Matrix3d() << 1, 0, 0, 0, -std::sin(tilt), -std::cos(tilt), 0, std::cos(tilt), -std::sin(tilt))
          .finished();
  for (double ahead : {2.0, 4.0, 6.0}) {
    const Eigen::Vector3d p_map(0.5, ahead, 0), cam(0, 0, 2.5);
    const Eigen::Vector3d c = R_camera_map * (p_map - cam), n = R_camera_map * Eigen::Vector3d(0, 0, 1);
    const double b = (circle_image_centre(K, c, n, 0.04) - project(K, c)).norm();
    std::printf("floor disc r 0.04 m, %.0f m ahead, 0.5 m aside: |bias| %.4f px\n", ahead, b);
    EXPECT_LT(b, 0.5);
  }
}
