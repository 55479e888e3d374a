// Triangulation: exact recovery, covariance vs Monte Carlo, Cramer-Rao bound, fixed vs free height,
// outliers, too few cameras, association. Rigs are built here from look_at poses; the truth is the
// point used to generate the pixels.
#include "multicam_localization/geometry/triangulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace mcl::geometry;
using mcl::camera::Distortion;
using mcl::camera::DistortionModel;
using mcl::camera::PinholeCamera;

namespace {

PinholeCamera lab_camera(bool distorted = true) {
  Eigen::Matrix3d K;
  K << 900, 0, 639.5, 0, 900, 359.5, 0, 0, 1;
  Distortion d;
  if (distorted) d = Distortion::from_vector({-0.12, 0.05, 0.001, -0.0005, -0.01});
  return PinholeCamera(K, d, 1280, 720);
}

// n cameras on a circle of radius 3.5 m around the lab centre (3, 2.5), 2.5 m high, looking at the
// centre at 0.3 m: ranges of ~3.5-4.5 m to targets near the centre, like the sim's lab.
std::vector<CameraView> ring_rig(int n, bool distorted = true, double height_above_m = 2.2) {
  std::vector<CameraView> views;
  const Eigen::Vector3d centre(3.0, 2.5, 0.3);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.3;
    CameraView v;
    v.name = "cam" + std::to_string(i + 1);
    v.camera = lab_camera(distorted);
    v.T_map_camera = look_at(centre + Eigen::Vector3d(3.5 * std::cos(a), 3.5 * std::sin(a), height_above_m), centre);
    views.push_back(v);
  }
  return views;
}

std::vector<PixelObservation> observe(const std::vector<CameraView>& views, const Eigen::Vector3d& X,
                                      double sigma_px = 0.0, std::mt19937* rng = nullptr) {
  std::vector<PixelObservation> obs;
  std::normal_distribution<double> noise(0.0, 1.0);
  for (size_t i = 0; i < views.size(); ++i) {
    const auto uv = views[i].camera.project(invert(views[i].T_map_camera) * X);
    if (!uv || !views[i].camera.in_image(*uv)) continue;
    PixelObservation o;
    o.camera = static_cast<int>(i);
    o.pixel = *uv;
    if (rng) o.pixel += sigma_px * Eigen::Vector2d(noise(*rng), noise(*rng));
    o.covariance_px2 = Eigen::Matrix2d::Identity() * sigma_px * sigma_px;
    obs.push_back(o);
  }
  return obs;
}

Eigen::Matrix3d empirical_covariance(const std::vector<Eigen::Vector3d>& errors) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& e : errors) mean += e;
  mean /= errors.size();
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& e : errors) C += (e - mean) * (e - mean).transpose();
  return C / (errors.size() - 1);
}

}  // namespace

TEST(LookAt, OpticalAxesPointAtTarget) {
  const Transform T = look_at({0, 0, 2}, {4, 0, 2});
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d(1, 0, 0)).norm(), 0, 1e-15);   // z forward
  EXPECT_NEAR((T.linear().col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-15);  // y down
  EXPECT_NEAR((T.linear().col(0) - Eigen::Vector3d(0, -1, 0)).norm(), 0, 1e-15);  // x right (looking +x, right is -y)
  EXPECT_THROW(look_at({0, 0, 2}, {0, 0, 0}), std::invalid_argument);
}

TEST(Triangulation, ExactRecoveryNoiseFree) {
  const auto views = ring_rig(4);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d X(3.0 + u(rng), 2.5 + u(rng), 0.3 + 0.3 * u(rng));
    const auto obs = observe(views, X);
    ASSERT_EQ(obs.size(), 4u);
    const auto dlt = triangulate_dlt(views, obs);
    ASSERT_TRUE(dlt);
    EXPECT_LT((*dlt - X).norm(), 1e-9);
    const auto fixed = triangulate_dlt_fixed_height(views, obs, X.z());
    ASSERT_TRUE(fixed);
    EXPECT_LT((*fixed - X).norm(), 1e-9);
    const auto res = triangulate(views, obs);
    ASSERT_TRUE(res.ok) << res.error;
    EXPECT_LT((res.position_map - X).norm(), 1e-9);
    EXPECT_EQ(res.used_cameras.size(), 4u);
    EXPECT_TRUE(res.rejected_cameras.empty());
    TriangulationOptions fixed_options;
    fixed_options.fixed_height_m = X.z();
    const auto res_fixed = triangulate(views, obs, fixed_options);
    ASSERT_TRUE(res_fixed.ok) << res_fixed.error;
    EXPECT_LT((res_fixed.position_map - X).norm(), 1e-9);
    EXPECT_EQ(res_fixed.covariance_m2(2, 2), 0.0);
  }
}

// Closed form: two distortion-free cameras at distance d with perpendicular optical axes. Camera A
// looks along +x and measures y and z, camera B looks along +y and measures x and z, each with a
// lateral standard deviation sigma d / f. So var x = var y = (sigma d / f)^2, var z = half of it.
TEST(Triangulation, CramerRaoClosedFormForPerpendicularCameras) {
  const double d = 4.0, f = 900, sigma = 0.7;
  const Eigen::Vector3d X(0, 0, 1);
  std::vector<CameraView> views(2);
  views[0].camera = lab_camera(false);
  views[1].camera = lab_camera(false);
  views[0].T_map_camera = look_at(X - Eigen::Vector3d(d, 0, 0), X);
  views[1].T_map_camera = look_at(X - Eigen::Vector3d(0, d, 0), X);
  const auto C = cramer_rao_bound(views, X, sigma);
  ASSERT_TRUE(C);
  const double s2 = std::pow(sigma * d / f, 2);
  EXPECT_NEAR((*C)(0, 0), s2, 1e-9 * s2);
  EXPECT_NEAR((*C)(1, 1), s2, 1e-9 * s2);
  EXPECT_NEAR((*C)(2, 2), s2 / 2, 1e-9 * s2);
  EXPECT_NEAR((*C)(0, 1), 0, 1e-9 * s2);
  // One camera alone cannot determine depth.
  EXPECT_FALSE(cramer_rao_bound({views[0]}, X, sigma));
}

// The predicted covariance matches the spread of 2000 noisy fixes within 15 % (the sampling error
// of a variance from 2000 samples is ~3 %).
TEST(Triangulation, PredictedCovarianceMatchesMonteCarlo) {
  const auto views = ring_rig(4);
  const Eigen::Vector3d X(3.6, 2.1, 0.35);
  const double sigma = 0.8;
  std::mt19937 rng(42);
  std::vector<Eigen::Vector3d> errors;
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    const auto res = triangulate(views, observe(views, X, sigma, &rng));
    ASSERT_TRUE(res.ok) << res.error;
    errors.push_back(res.position_map - X);
    predicted += res.covariance_m2 / trials;
  }
  const Eigen::Matrix3d empirical = empirical_covariance(errors);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(empirical(i, i) / predicted(i, i), 1.0, 0.15) << "axis " << i;
  EXPECT_NEAR(empirical.trace() / predicted.trace(), 1.0, 0.15);
  // Whitened squared errors: mean 3 (chi-square with 3 dof) when the covariance is right.
  double mean_nees = 0;
  for (const auto& e : errors) mean_nees += e.dot(predicted.inverse() * e) / trials;
  EXPECT_NEAR(mean_nees, 3.0, 0.3);
}

// Camera pose uncertainty (as from an extrinsic calibration) changes the spread: each trial draws
// the true poses around the nominal ones and the pixels from the true poses; the triangulator only
// knows the nominal poses and their covariance.
TEST(Triangulation, PoseUncertaintyInPredictedCovarianceMatchesMonteCarlo) {
  auto nominal = ring_rig(4);
  Matrix6d pose_cov = Matrix6d::Zero();
  pose_cov.diagonal() << 4e-6, 4e-6, 4e-6, 1e-6, 1e-6, 1e-6;  // 2 mm centre, 1 mrad rotation
  for (auto& v : nominal) v.pose_covariance = pose_cov;
  const Eigen::Vector3d X(2.7, 2.9, 0.3);
  const double sigma = 0.3;
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0, 1);
  std::vector<Eigen::Vector3d> errors;
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d pixel_only = Eigen::Matrix3d::Zero();
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    auto truth = nominal;
    for (auto& v : truth) {
      const Eigen::Vector3d dc(2e-3 * n01(rng), 2e-3 * n01(rng), 2e-3 * n01(rng));
      const Eigen::Vector3d dtheta(1e-3 * n01(rng), 1e-3 * n01(rng), 1e-3 * n01(rng));
      v.T_map_camera =
          make_transform(rotation_from_rodrigues(dtheta) * v.T_map_camera.linear(), v.T_map_camera.translation() + dc);
    }
    const auto obs = observe(truth, X, sigma, &rng);
    const auto res = triangulate(nominal, obs);
    ASSERT_TRUE(res.ok) << res.error;
    errors.push_back(res.position_map - X);
    predicted += res.covariance_m2 / trials;
    TriangulationOptions no_pose;
    no_pose.use_pose_covariance = false;
    pixel_only += *predicted_covariance(nominal, obs, X, no_pose) / trials;
  }
  const Eigen::Matrix3d empirical = empirical_covariance(errors);
  EXPECT_NEAR(empirical.trace() / predicted.trace(), 1.0, 0.15);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(empirical(i, i) / predicted(i, i), 1.0, 0.15) << "axis " << i;
  // Ignoring the pose term would understate the error by far.
  EXPECT_GT(empirical.trace() / pixel_only.trace(), 2.0);
}

// The refined estimate is efficient: its RMS error is within 10 % of the Cramer-Rao bound at every
// noise level, and scales linearly with the pixel noise.
TEST(Triangulation, AccuracyVersusNoiseAgainstCramerRao) {
  const auto views = ring_rig(4);
  const Eigen::Vector3d X(3.3, 2.2, 0.4);
  std::mt19937 rng(3);
  for (double sigma : {0.1, 0.5, 1.0, 3.0}) {
    const auto crlb = cramer_rao_bound(views, X, sigma);
    ASSERT_TRUE(crlb);
    double sq = 0, sq_dlt = 0;
    const int trials = 1000;
    for (int t = 0; t < trials; ++t) {
      const auto obs = observe(views, X, sigma, &rng);
      const auto res = triangulate(views, obs);
      ASSERT_TRUE(res.ok) << res.error;
      sq += (res.position_map - X).squaredNorm();
      sq_dlt += (*triangulate_dlt(views, obs) - X).squaredNorm();
    }
    const double ratio = std::sqrt(sq / trials / crlb->trace());
    EXPECT_NEAR(ratio, 1.0, 0.1) << "sigma " << sigma;
    // The algebraic DLT is no better than the bound (it cannot be, being unbiased to first order).
    EXPECT_GT(std::sqrt(sq_dlt / trials / crlb->trace()), 0.95) << "sigma " << sigma;
  }
}

// Knowing the height removes the z unknown and its correlation with x-y. Seed 001's best pairs were
// often two cameras on the same side: there the depth error along the (downward) rays mixes z and
// x-y, and fixing z removes most of it. With a wide rig the gain is small but never negative.
TEST(Triangulation, FixedHeightBeatsFreeHeightInXY) {
  const Eigen::Vector3d X(3.0, 2.5, 0.3);
  std::vector<CameraView> narrow(2);
  for (int i = 0; i < 2; ++i) {
    narrow[i].camera = lab_camera();
    narrow[i].T_map_camera = look_at({2.5 + 1.0 * i, -1.0, 2.5}, X);
  }
  struct Case {
    std::vector<CameraView> views;
    double min_gain;  // required ratio of free to fixed x-y mean squared error
  };
  for (const Case& c : {Case{narrow, 3.0}, Case{ring_rig(3), 0.95}}) {
    const double sigma = 1.0;
    std::mt19937 rng(11);
    TriangulationOptions fixed;
    fixed.fixed_height_m = X.z();
    double sq_free = 0, sq_fixed = 0;
    Eigen::Matrix3d pred_fixed = Eigen::Matrix3d::Zero(), pred_free = Eigen::Matrix3d::Zero();
    const int trials = 1000;
    for (int t = 0; t < trials; ++t) {
      const auto obs = observe(c.views, X, sigma, &rng);
      const auto a = triangulate(c.views, obs);
      const auto b = triangulate(c.views, obs, fixed);
      ASSERT_TRUE(a.ok && b.ok) << a.error << b.error;
      sq_free += (a.position_map - X).head<2>().squaredNorm();
      sq_fixed += (b.position_map - X).head<2>().squaredNorm();
      EXPECT_DOUBLE_EQ(b.position_map.z(), X.z());
      pred_free += a.covariance_m2 / trials;
      pred_fixed += b.covariance_m2 / trials;
    }
    const double xy_free = pred_free(0, 0) + pred_free(1, 1), xy_fixed = pred_fixed(0, 0) + pred_fixed(1, 1);
    const size_t n = c.views.size();
    EXPECT_GT(sq_free / sq_fixed, c.min_gain) << n << " cameras";
    EXPECT_NEAR(sq_fixed / trials / xy_fixed, 1.0, 0.15) << n << " cameras";
    EXPECT_NEAR(sq_free / trials / xy_free, 1.0, 0.15) << n << " cameras";
    EXPECT_LE(xy_fixed, xy_free * (1 + 1e-9));
  }
}

// A camera whose believed pose is 1.5 degrees off (a bumped camera) is rejected, with RANSAC (4+
// cameras) and with the leave-one-out gate (3 cameras), and the fix stays accurate.
TEST(Triangulation, CameraWithWrongPoseIsRejected) {
  for (int n : {3, 4, 6}) {
    const auto truth = ring_rig(n);
    auto believed = truth;
    const int bad = 1;
    believed[bad].T_map_camera.linear() =
        rotation_from_angle_axis({0.3, 1, 0.2}, 1.5 * M_PI / 180) * believed[bad].T_map_camera.linear();
    std::mt19937 rng(5);
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d X(3.0 + 0.03 * k, 2.4, 0.3);
      const auto obs = observe(truth, X, 0.5, &rng);
      const auto res = triangulate(believed, obs);
      ASSERT_TRUE(res.ok) << "n=" << n << ": " << res.error;
      ASSERT_EQ(res.rejected_cameras.size(), 1u) << "n=" << n;
      EXPECT_EQ(res.rejected_cameras[0], bad);
      EXPECT_EQ(static_cast<int>(res.used_cameras.size()), n - 1);
      EXPECT_LT((res.position_map - X).norm(), 0.01) << "n=" << n;
    }
  }
  // With only two cameras the disagreement is detected but cannot be attributed: a clear error.
  const auto truth = ring_rig(2);
  auto believed = truth;
  believed[1].T_map_camera.linear() = rotation_x(1.5 * M_PI / 180) * believed[1].T_map_camera.linear();
  const auto res = triangulate(believed, observe(truth, {3, 2.5, 0.3}, 0.5));
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.error.find("disagree"), std::string::npos) << res.error;
}

TEST(Triangulation, FewerThanTwoCamerasIsAClearError) {
  const auto views = ring_rig(4);
  const auto all = observe(views, {3, 2.5, 0.3});
  for (size_t n : {0u, 1u}) {
    const std::vector<PixelObservation> obs(all.begin(), all.begin() + n);
    const auto res = triangulate(views, obs);
    EXPECT_FALSE(res.ok);
    EXPECT_NE(res.error.find("at least 2"), std::string::npos) << res.error;
  }
  // min_cameras above what is visible.
  TriangulationOptions o;
  o.min_cameras = 3;
  EXPECT_FALSE(triangulate(views, {all[0], all[1]}, o).ok);
  // Bad indices and duplicates are reported, not undefined behaviour.
  auto wrong = all;
  wrong[0].camera = 9;
  EXPECT_NE(triangulate(views, wrong).error.find("camera 9"), std::string::npos);
  auto dup = all;
  dup[1].camera = dup[0].camera;
  EXPECT_NE(triangulate(views, dup).error.find("several observations"), std::string::npos);
  // Non-finite pixels are dropped as unusable.
  auto nan = all;
  nan[0].pixel.x() = std::nan("");
  const auto res = triangulate(views, nan);
  EXPECT_TRUE(res.ok);
  EXPECT_EQ(res.rejected_cameras, std::vector<int>{0});
}

// The predicted-best pair is the pair whose predicted covariance has the smallest trace (checked
// by brute force), and the weighted use of all cameras predicts less variance than any pair.
TEST(Triangulation, SubsetChoiceMinimizesPredictedVariance) {
  auto views = ring_rig(5);
  const Eigen::Vector3d X(4.2, 2.0, 0.3);  // off centre: the cameras differ in range and angle
  const auto obs = observe(views, X);
  TriangulationOptions pair;
  pair.subset = SubsetPolicy::kBestPredictedPair;
  const auto res_pair = triangulate(views, obs, pair);
  ASSERT_TRUE(res_pair.ok) << res_pair.error;
  ASSERT_EQ(res_pair.used_cameras.size(), 2u);
  double best = 1e9;
  std::vector<int> best_pair;
  for (size_t a = 0; a < obs.size(); ++a)
    for (size_t b = a + 1; b < obs.size(); ++b) {
      const double tr = predicted_covariance(views, {obs[a], obs[b]}, X, {})->trace();
      if (tr < best) {
        best = tr;
        best_pair = {obs[a].camera, obs[b].camera};
      }
    }
  EXPECT_EQ(res_pair.used_cameras, best_pair);
  const auto res_all = triangulate(views, obs);
  EXPECT_LT(res_all.covariance_m2.trace(), res_pair.covariance_m2.trace());
  TriangulationOptions three;
  three.subset = SubsetPolicy::kBestPredictedSubset;
  three.max_cameras = 3;
  const auto res3 = triangulate(views, obs, three);
  ASSERT_TRUE(res3.ok);
  EXPECT_EQ(res3.used_cameras.size(), 3u);
  EXPECT_LE(res3.covariance_m2.trace(), res_pair.covariance_m2.trace());
  EXPECT_GE(res3.covariance_m2.trace(), res_all.covariance_m2.trace());
}

// Two same-colour blobs in every camera (the target and a second object 0.8 m away), listed in a
// different order in each camera: association picks the target's blob everywhere.
TEST(Triangulation, AssociationPicksConsistentBlobs) {
  const auto views = ring_rig(4);
  const Eigen::Vector3d target(3.2, 2.4, 0.3), other(2.5, 2.9, 0.3);
  std::mt19937 rng(9);
  const auto a = observe(views, target, 0.5, &rng);
  const auto b = observe(views, other, 0.5, &rng);
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 4u);
  // The target is seen by more cameras than the other object: association keeps the target.
  std::vector<std::vector<PixelObservation>> candidates{{a[0]}, {a[1], b[1]}, {b[2], a[2]}, {a[3], b[3]}};
  auto chosen = associate(views, candidates);
  ASSERT_EQ(chosen.size(), 4u);
  for (const auto& o : chosen) EXPECT_LT((o.pixel - a[o.camera].pixel).norm(), 1e-12) << "camera " << o.camera;
  // A camera that sees only the other object is left out, not mismatched.
  candidates = {{a[0]}, {b[1], a[1]}, {b[2]}, {a[3]}};
  chosen = associate(views, candidates);
  ASSERT_EQ(chosen.size(), 3u);
  for (const auto& o : chosen) {
    EXPECT_NE(o.camera, 2);
    EXPECT_LT((o.pixel - a[o.camera].pixel).norm(), 1e-12) << "camera " << o.camera;
  }
  const auto res = triangulate(views, chosen);
  ASSERT_TRUE(res.ok);
  EXPECT_LT((res.position_map - target).norm(), 0.01);
  // Nothing consistent: a single camera with candidates.
  EXPECT_TRUE(associate(views, {{a[0], b[0]}, {}, {}, {}}).empty());
}

// A person's jacket in the marker's colour, 0.45 m below the marker: it is a real point, so the
// cameras that see it agree on it. Only the marker's known height tells the two apart.
TEST(Triangulation, HeightGateKeepsTheMarkerAndRefusesAJacketAtAnotherHeight) {
  const auto views = ring_rig(4);
  const Eigen::Vector3d marker(3.2, 2.4, 1.65), jacket(2.6, 2.8, 1.20);
  std::mt19937 rng(4);
  const auto m = observe(views, marker, 0.5, &rng);
  const auto j = observe(views, jacket, 0.5, &rng);
  ASSERT_EQ(m.size(), 4u);
  ASSERT_EQ(j.size(), 4u);
  TriangulationOptions gated;
  gated.expected_height_m = 1.65;
  gated.height_gate_m = 0.15;
  // Each camera sees the jacket more often than not: without the gate the jacket's consistent
  // hypothesis (3 cameras) wins the association; with it, the marker's.
  const std::vector<std::vector<PixelObservation>> candidates{{m[0], j[0]}, {j[1]}, {m[2], j[2]}, {m[3], j[3]}};
  const auto ungated_choice = triangulate(views, associate(views, candidates));
  ASSERT_TRUE(ungated_choice.ok);
  EXPECT_LT((ungated_choice.position_map - jacket).norm(), 0.02);
  const auto chosen = associate(views, candidates, gated);
  ASSERT_EQ(chosen.size(), 3u);
  const auto res = triangulate(views, chosen, gated);
  ASSERT_TRUE(res.ok) << res.error;
  EXPECT_LT((res.position_map - marker).norm(), 0.01);
  // One blob per camera, two on each object: RANSAC takes the pair at the marker's height.
  const auto split = triangulate(views, {m[0], j[1], m[2], j[3]}, gated);
  ASSERT_TRUE(split.ok) << split.error;
  EXPECT_LT((split.position_map - marker).norm(), 0.01);
  // Every camera sees only the jacket: no fix, and the reason names the height.
  const auto only_jacket = triangulate(views, j, gated);
  EXPECT_FALSE(only_jacket.ok);
  EXPECT_TRUE(only_jacket.off_height);
  EXPECT_NE(only_jacket.error.find("height"), std::string::npos) << only_jacket.error;
  EXPECT_TRUE(triangulate(views, j).ok);  // without the gate it is a fix
  // The marker itself passes, and the gate leaves its estimate alone.
  const auto at_marker = triangulate(views, m, gated), plain = triangulate(views, m);
  ASSERT_TRUE(at_marker.ok && plain.ok);
  EXPECT_LT((at_marker.position_map - plain.position_map).norm(), 1e-12);
  EXPECT_FALSE(at_expected_height(gated, jacket));
  EXPECT_TRUE(at_expected_height(gated, marker + Eigen::Vector3d(0, 0, 0.14)));
}

// The sphere's silhouette, traced independently: the rays tangent to the sphere form a cone of
// half-angle asin(r / d) about the centre's direction; their image (no distortion) is a polygon
// whose area centroid must be where sphere_centroid_offset_px puts the blob.
TEST(SphereCentroid, OffsetMatchesTracedSilhouetteCentroid) {
  const PinholeCamera cam = lab_camera(false);
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(1.5, 0.8, 4.0), Eigen::Vector3d(-1.2, 0.1, 3.0),
                                   Eigen::Vector3d(0, 0, 4.0), Eigen::Vector3d(2.0, -1.0, 2.5)}) {
    const double r = 0.06;
    const double alpha = std::asin(r / c.norm());
    const Eigen::Vector3d axis = c.normalized();
    const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
    std::vector<Eigen::Vector2d> poly;
    const int m = 20000;
    for (int i = 0; i < m; ++i) {
      const double phi = 2 * M_PI * i / m;
      const Eigen::Vector3d ray = std::cos(alpha) * axis + std::sin(alpha) * (std::cos(phi) * e1 + std::sin(phi) * e2);
      poly.push_back(*cam.project(ray));
    }
    double A = 0;
    Eigen::Vector2d C = Eigen::Vector2d::Zero();
    for (int i = 0; i < m; ++i) {
      const auto& p = poly[i];
      const auto& q = poly[(i + 1) % m];
      const double cross = p.x() * q.y() - q.x() * p.y();
      A += cross / 2;
      C += (p + q) * cross / 6;
    }
    C /= A;
    const Eigen::Vector2d expected = C - *cam.project(c);
    const Eigen::Vector2d offset = sphere_centroid_offset_px(cam, c, r);
    EXPECT_LT((offset - expected).norm(), 1e-4)
        << c.transpose() << ": " << offset.transpose() << " vs " << expected.transpose();
    if (c.head<2>().norm() > 0) {
      EXPECT_GT(offset.dot(c.head<2>()), 0) << "pushed outwards";
    } else {
      EXPECT_LT(offset.norm(), 1e-12);  // on the axis: a circle centred on the projection
    }
  }
}
