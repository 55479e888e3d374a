#include "multicam_localization/geometry/marker_offset.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <random>

using namespace mcl::geometry;

namespace {
constexpr double kDeg = M_PI / 180.0;

// Rodrigues' rotation formula written out, independent of Eigen::AngleAxis.
Eigen::Matrix3d rodrigues_closed_form(Eigen::Vector3d n, double theta) {
  n.normalize();
  Eigen::Matrix3d N;
  N << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
  return std::cos(theta) * Eigen::Matrix3d::Identity() + std::sin(theta) * N +
         (1 - std::cos(theta)) * n * n.transpose();
}
}  // namespace

// Seed 003 question 2(a): the camera frame is a rotation by theta about n followed by a translation
// T: p_c = R(n, theta) p_w + T, while a free vector only rotates: v_c = R v_w.
TEST(Seed003, AngleAxisCase1) {
  const Transform T_c_w = make_transform(rotation_from_angle_axis({0, 0, 1}, 60 * kDeg), {0, 0, 1});
  const Eigen::Vector3d p_c = T_c_w * Eigen::Vector3d(0, 0, 0);
  const Eigen::Vector3d v_c = T_c_w.linear() * Eigen::Vector3d(0, 0, 1);
  // A rotation about z leaves the origin and the z axis where they are; only T moves the point.
  EXPECT_NEAR((p_c - Eigen::Vector3d(0, 0, 1)).norm(), 0, 1e-15);
  EXPECT_NEAR((v_c - Eigen::Vector3d(0, 0, 1)).norm(), 0, 1e-15);
  // And a vector in the xy plane turns by 60 degrees: x -> (cos60, sin60, 0).
  const Eigen::Vector3d x_c = T_c_w.linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((x_c - Eigen::Vector3d(0.5, std::sqrt(3) / 2, 0)).norm(), 0, 1e-15);
}

TEST(Seed003, AngleAxisCase2) {
  const Eigen::Vector3d n(0, 0.5, 0.5);  // not unit in the assignment: the direction is what counts
  const double theta = 25 * kDeg;
  const Transform T_c_w = make_transform(rotation_from_angle_axis(n, theta), {-1, -2, -5});
  const Eigen::Vector3d p_w(2, 1, 3), v_w(0.5, 0.2, 0.3);
  const Eigen::Matrix3d R = rodrigues_closed_form(n, theta);
  EXPECT_NEAR((T_c_w * p_w - (R * p_w + Eigen::Vector3d(-1, -2, -5))).norm(), 0, 1e-14);
  EXPECT_NEAR((T_c_w.linear() * v_w - R * v_w).norm(), 0, 1e-14);
  // The rotation preserves the component along the axis and the length.
  const Eigen::Vector3d axis = n.normalized();
  EXPECT_NEAR((T_c_w.linear() * v_w).dot(axis), v_w.dot(axis), 1e-14);
  EXPECT_NEAR((T_c_w.linear() * v_w).norm(), v_w.norm(), 1e-14);
  // Angle-axis recovered from the matrix.
  Eigen::Vector3d axis_back;
  double angle_back = 0;
  angle_axis_from_rotation(T_c_w.linear(), axis_back, angle_back);
  EXPECT_NEAR(angle_back, theta, 1e-14);
  EXPECT_NEAR((axis_back - axis).norm(), 0, 1e-14);
}

TEST(RigidTransform, ComposeAndInvert) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 100; ++i) {
    const Transform A = make_transform(rotation_from_rodrigues({g(rng), g(rng), g(rng)}), {g(rng), g(rng), g(rng)});
    const Transform B = make_transform(rotation_from_rodrigues({g(rng), g(rng), g(rng)}), {g(rng), g(rng), g(rng)});
    const Eigen::Vector3d p(g(rng), g(rng), g(rng));
    EXPECT_NEAR((compose(A, B) * p - A * (B * p)).norm(), 0, 1e-12);
    EXPECT_NEAR((invert(A) * (A * p) - p).norm(), 0, 1e-12);
    EXPECT_NEAR((compose(A, invert(A)).matrix() - Eigen::Matrix4d::Identity()).norm(), 0, 1e-12);
  }
}

TEST(RigidTransform, RodriguesMatchesOpenCV) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d rvec(u(rng), u(rng), u(rng));
    if (rvec.norm() >= M_PI) continue;  // outside (-pi, pi) the vector is not the canonical one
    cv::Mat R_cv;
    cv::Rodrigues(cv::Vec3d(rvec.x(), rvec.y(), rvec.z()), R_cv);
    const Eigen::Matrix3d R = rotation_from_rodrigues(rvec);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(R(r, c), R_cv.at<double>(r, c), 1e-12);
    EXPECT_NEAR((rodrigues_from_rotation(R) - rvec).norm(), 0, 1e-10);
  }
  EXPECT_NEAR(rodrigues_from_rotation(Eigen::Matrix3d::Identity()).norm(), 0, 1e-15);
}

TEST(RigidTransform, RotationAngleBetweenAndNearestRotation) {
  EXPECT_NEAR(rotation_angle_between(rotation_z(0.1), rotation_z(0.35)), 0.25, 1e-14);
  EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), rotation_x(M_PI)), M_PI, 1e-12);
  Eigen::Matrix3d noisy = rotation_y(0.3);
  noisy(0, 1) += 1e-4;
  const Eigen::Matrix3d fixed = nearest_rotation(noisy);
  EXPECT_NEAR((fixed.transpose() * fixed - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(fixed.determinant(), 1.0, 1e-12);
  EXPECT_THROW(rotation_from_angle_axis({0, 0, 0}, 1.0), std::invalid_argument);
}

// The triangulator's base_pose: straight below the marker, a horizontal marker offset widens x and y
// by r^2/2 (unknown yaw), z and the off-diagonal terms unchanged.
TEST(MarkerOffset, BaseBelowMarker) {
  Eigen::Matrix3d C;
  C << 4e-4, 1e-5, 0, 1e-5, 9e-4, 2e-6, 0, 2e-6, 1e-3;
  const auto b = mcl::geometry::base_below_marker({1.0, 2.0, 0.45}, C, {0.03, -0.04, 0.35});
  EXPECT_TRUE(b.position_m.isApprox(Eigen::Vector3d(1.0, 2.0, 0.10)));
  Eigen::Matrix3d expected = C;
  expected(0, 0) += 0.0025 / 2;
  expected(1, 1) += 0.0025 / 2;
  EXPECT_TRUE(b.covariance_m2.isApprox(expected, 1e-12));
  const auto centred = mcl::geometry::base_below_marker({1.0, 2.0, 0.45}, C, {0.0, 0.0, 0.45});
  EXPECT_TRUE(centred.covariance_m2.isApprox(C));
  EXPECT_NEAR(centred.position_m.z(), 0.0, 1e-15);
}
