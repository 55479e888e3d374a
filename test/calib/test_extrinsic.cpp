// PnP, the reference frame from a distance matrix (MDS), floor-board numbering, tags, joint bundle
// adjustment and hand-eye, on synthetic data with exact truth.
#include "multicam_localization/calib/bundle_adjustment.hpp"
#include "multicam_localization/calib/extrinsic.hpp"
#include "multicam_localization/calib/extrinsic_rig.hpp"
#include "multicam_localization/calib/hand_eye.hpp"
#include "multicam_localization/calib/reference_frame.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace mcl::calib;
namespace geo = mcl::geometry;

namespace {

mcl::camera::CameraCalibration lab_camera() {
  mcl::camera::CameraCalibration c;
  c.width = 1280;
  c.height = 720;
  c.K << 1255, 0, 640, 0, 1255, 360, 0, 0, 1;
  c.D = {-0.12, 0.05, 0.0004, -0.0002, -0.01};
  c.set_monocular_projection();
  return c;
}

// A camera at `centre` looking at `target` (optical frame: z forward, y down).
geo::Transform look_at(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_map_camera;
  R_map_camera << x, y, z;
  return geo::invert(geo::make_transform(R_map_camera, centre));
}

std::vector<Eigen::Vector2d> project_all(const mcl::camera::CameraCalibration& c, const geo::Transform& T_camera_map,
                                         const std::vector<Eigen::Vector3d>& pts, double noise, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : pts) out.push_back(*c.pinhole().project(T_camera_map * p) + Eigen::Vector2d(n(rng), n(rng)));
  return out;
}

std::vector<Eigen::Vector3d> floor_points() {
  return {{0, 0, 0}, {3, 0, 0}, {0.5, 2.5, 0}, {2.8, 2.2, 0}, {1.5, 1.2, 0}, {0.2, 1.4, 0.8}};
}

}  // namespace

TEST(Pnp, ExactDataAllMethods) {
  const auto cam = lab_camera();
  const auto T = look_at({4.0, -1.5, 2.6}, {1.5, 1.2, 0});
  const auto pts = floor_points();
  const auto px = project_all(cam, T, pts, 0.0);
  for (auto m : {PnpMethod::kAuto, PnpMethod::kSqpnp, PnpMethod::kEpnp, PnpMethod::kIterative}) {
    PnpOptions opt;
    opt.method = m;
    const auto res = solve_pnp(pts, px, cam, opt);
    EXPECT_LT((res.camera_centre() - Eigen::Vector3d(4.0, -1.5, 2.6)).norm(), 1e-6) << res.method;
    EXPECT_LT(geo::rotation_angle_between(res.T_camera_map.linear(), T.linear()), 1e-8);
    EXPECT_LT(res.rms_px, 1e-6);
  }
  // Planar subset: IPPE chosen automatically.
  std::vector<Eigen::Vector3d> planar(pts.begin(), pts.begin() + 5);
  std::vector<Eigen::Vector2d> planar_px(px.begin(), px.begin() + 5);
  const auto res = solve_pnp(planar, planar_px, cam);
  EXPECT_EQ(res.method, "ippe");
  EXPECT_LT((res.camera_centre() - Eigen::Vector3d(4.0, -1.5, 2.6)).norm(), 1e-6);
}

TEST(Pnp, CovarianceMatchesMonteCarloScatter) {
  const auto cam = lab_camera();
  const auto T = look_at({4.0, -1.5, 2.6}, {1.5, 1.2, 0});
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j) pts.emplace_back(0.5 * i, 0.5 * j, (i + j) % 3 == 0 ? 0.4 : 0.0);
  const double sigma = 0.5;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> centres;
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  const int trials = 200;
  for (int k = 0; k < trials; ++k) {
    const auto res = solve_pnp(pts, project_all(cam, T, pts, sigma, 100 + k), cam);
    centres.push_back(res.camera_centre());
    mean += res.camera_centre();
    predicted += res.centre_covariance;
  }
  mean /= trials;
  predicted /= trials;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& c : centres) scatter += (c - mean) * (c - mean).transpose();
  scatter /= trials - 1;
  // Trace of the Jacobian covariance vs the empirical one: within 25 % (200 trials).
  EXPECT_NEAR(predicted.trace() / scatter.trace(), 1.0, 0.25);
  EXPECT_LT((mean - Eigen::Vector3d(4.0, -1.5, 2.6)).norm(), 0.01);
}

TEST(Pnp, RansacRejectsOutliersAndBadInputIsRefused) {
  const auto cam = lab_camera();
  const auto T = look_at({-1.0, -2.0, 2.8}, {1.5, 1.2, 0});
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) pts.emplace_back(0.6 * i, 0.6 * j, 0.0);
  auto px = project_all(cam, T, pts, 0.2);
  px[3] += Eigen::Vector2d(60, -40);
  px[11] += Eigen::Vector2d(-80, 30);
  PnpOptions opt;
  opt.ransac = true;
  const auto res = solve_pnp(pts, px, cam, opt);
  EXPECT_EQ(res.inliers.size(), pts.size() - 2);
  EXPECT_LT((res.camera_centre() - Eigen::Vector3d(-1.0, -2.0, 2.8)).norm(), 0.01);
  EXPECT_GT(res.residuals_px[3], 30);

  EXPECT_THROW(solve_pnp({pts.begin(), pts.begin() + 3}, {px.begin(), px.begin() + 3}, cam), std::invalid_argument);
  std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_THROW(solve_pnp(line, project_all(cam, T, line, 0), cam), std::invalid_argument);
  auto nan_px = px;
  nan_px[0].x() = NAN;
  EXPECT_THROW(solve_pnp(pts, nan_px, cam), std::invalid_argument);
}

TEST(ReferenceFrame, DistanceMatrixRecoversLayout) {
  // Truth in the convention: p1 origin, p2 on +x, p3 on +y side.
  const std::vector<Eigen::Vector3d> truth{{0, 0, 0}, {4.2, 0, 0}, {3.9, 3.1, 0}, {0.3, 2.8, 0}, {2.0, 1.3, 0}};
  const int n = truth.size();
  Eigen::MatrixXd D(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) D(i, j) = (truth[i] - truth[j]).norm();
  auto fit = points_from_distance_matrix(D);
  for (int i = 0; i < n; ++i) EXPECT_LT((fit.points[i] - truth[i]).norm(), 1e-9) << i;
  EXPECT_LT(fit.rms_residual_m, 1e-9);

  // Laser-measurement noise of 2 mm: positions within a few mm, residual of that order.
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.002);
  Eigen::MatrixXd Dn = D;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) Dn(i, j) = Dn(j, i) = D(i, j) + noise(rng);
  fit = points_from_distance_matrix(Dn);
  for (int i = 0; i < n; ++i) EXPECT_LT((fit.points[i] - truth[i]).norm(), 0.008) << i;
  EXPECT_GT(fit.rms_residual_m, 1e-4);
  EXPECT_LT(fit.rms_residual_m, 0.004);

  // Given heights: slant distances, horizontal layout recovered, z taken from the heights.
  std::vector<double> heights{0, 0, 0.5, 0.2, 0};
  auto raised = truth;
  for (int i = 0; i < n; ++i) raised[i].z() = heights[i];
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) D(i, j) = (raised[i] - raised[j]).norm();
  fit = points_from_distance_matrix(D, heights);
  for (int i = 0; i < n; ++i) EXPECT_LT((fit.points[i] - raised[i]).norm(), 1e-9) << i;

  Eigen::MatrixXd bad = D;
  bad(0, 1) += 1.0;
  EXPECT_THROW(points_from_distance_matrix(bad), std::invalid_argument);
  Eigen::MatrixXd collinear(3, 3);
  collinear << 0, 1, 2, 1, 0, 1, 2, 1, 0;
  EXPECT_THROW(points_from_distance_matrix(collinear), std::invalid_argument);
}

TEST(ReferenceFrame, FrameFromThreePoints) {
  const geo::Transform T_survey_map =
      geo::make_transform(geo::rotation_z(0.7) * geo::rotation_x(0.05), Eigen::Vector3d(10, -3, 0.2));
  const Eigen::Vector3d a(0, 0, 0), b(3, 0, 0), c(1, 2, 0);
  const auto T_map_survey = frame_from_three_points(T_survey_map * a, T_survey_map * b, T_survey_map * c);
  EXPECT_LT((T_map_survey * (T_survey_map * c) - c).norm(), 1e-12);
  EXPECT_LT((T_map_survey * (T_survey_map * Eigen::Vector3d(2, 5, 1)) - Eigen::Vector3d(2, 5, 1)).norm(), 1e-12);
}

TEST(FloorBoard, NumberingIsTheSameFromEveryCamera) {
  const auto cam = lab_camera();
  FloorBoard fb;
  fb.board = {7, 5, 0.1};
  fb.first_corner_offset_m = {0.1, 0.1};
  // Points 1, 2, 3 on the outer corners of an 8x6-square board lying rotated on the floor.
  const geo::Transform T_map_board = geo::make_transform(geo::rotation_z(0.4), Eigen::Vector3d(1.0, 0.5, 0));
  const Eigen::Vector3d p1 = T_map_board * Eigen::Vector3d(0, 0, 0), p2 = T_map_board * Eigen::Vector3d(0.8, 0, 0),
                        p3 = T_map_board * Eigen::Vector3d(0, 0.6, 0);
  const auto corners_map = floor_board_points_map(fb, p1, p2, p3);
  ASSERT_EQ(corners_map.size(), 35u);
  EXPECT_LT((corners_map[0] - T_map_board * Eigen::Vector3d(0.1, 0.1, 0)).norm(), 1e-12);
  EXPECT_LT((corners_map[8] - T_map_board * Eigen::Vector3d(0.2, 0.2, 0)).norm(), 1e-12);

  // Two cameras on opposite sides; the detector orders each grid its own way (here: transposed
  // and reversed), the renumbering must agree.
  for (const auto& centre : {Eigen::Vector3d(4, -1, 2.5), Eigen::Vector3d(-2, 3, 2.5)}) {
    const auto T = look_at(centre, T_map_board * Eigen::Vector3d(0.4, 0.3, 0));
    const auto px = project_all(cam, T, corners_map, 0.0);
    // Detector order: 5 columns x 7 rows, starting at the far corner.
    std::vector<cv::Point2f> detected;
    for (int r = 0; r < 7; ++r)
      for (int c = 0; c < 5; ++c) {
        const auto& p = px[(4 - c) * 7 + (6 - r)];
        detected.emplace_back(p.x(), p.y());
      }
    const auto q = [&](const Eigen::Vector3d& p) {
      const auto uv = *cam.pinhole().project(T * p);
      return cv::Point2f(uv.x(), uv.y());
    };
    const auto numbered = number_board_corners(detected, 5, 7, fb.board, q(p1), q(p2), q(p3));
    for (size_t i = 0; i < numbered.size(); ++i) {
      EXPECT_LT(cv::norm(numbered[i] - cv::Point2f(px[i].x(), px[i].y())), 1e-3) << i;
    }
    // A 7x5 board configured as 6x5: refused.
    EXPECT_THROW(number_board_corners(detected, 5, 7, BoardSpec{6, 5, 0.1}, q(p1), q(p2), q(p3)),
                 std::invalid_argument);
  }
}

TEST(Tags, CornersInMapAndPoseFromTags) {
  const auto cam = lab_camera();
  std::vector<TagPose> tags;
  for (int i = 0; i < 3; ++i) {
    TagPose t;
    t.id = i;
    t.size_m = 0.16;
    t.T_map_tag = geo::make_transform(geo::rotation_x(M_PI), Eigen::Vector3d(0.8 * i, 0.4 * i * i, 0));
    tags.push_back(t);
  }
  const auto c0 = tag_corners_map(tags[0]);
  EXPECT_LT((c0[0] - Eigen::Vector3d(-0.08, -0.08, 0)).norm(), 1e-12);  // (-s/2, s/2) flipped by Rx(pi)
  std::vector<Eigen::Vector3d> pts;
  for (const auto& t : tags)
    for (const auto& p : tag_corners_map(t)) pts.push_back(p);
  const auto T = look_at({3.5, -1.0, 2.2}, {0.8, 0.5, 0});
  const auto res = solve_pnp(pts, project_all(cam, T, pts, 0.1), cam);
  EXPECT_LT((res.camera_centre() - Eigen::Vector3d(3.5, -1.0, 2.2)).norm(), 0.02);
}

TEST(JointRefinement, SharedTargetsImproveAllCameras) {
  const auto cam = lab_camera();
  const std::vector<Eigen::Vector3d> centres{{4, -1, 2.5}, {-1, -1.5, 2.6}, {-1.2, 4, 2.4}, {4.5, 4, 2.5}};
  std::vector<geo::Transform> truth;
  for (const auto& c : centres) truth.push_back(look_at(c, {1.5, 1.5, 0}));
  // 5 surveyed reference points (fixed) and 40 shared target points (free) on the floor.
  std::vector<BaPoint> points;
  for (const auto& p : floor_points()) points.push_back({p, true});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 3.0);
  std::normal_distribution<double> n(0, 0.3);
  std::vector<Eigen::Vector3d> target_truth;
  for (int k = 0; k < 40; ++k) {
    target_truth.emplace_back(u(rng), u(rng), 0.0);
    points.push_back({target_truth.back() + Eigen::Vector3d(0.05, -0.04, 0.03), false});
  }
  std::vector<BaObservation> obs;
  std::vector<BaCamera> cams;
  for (size_t i = 0; i < truth.size(); ++i) {
    const auto px_points = project_all(cam, truth[i], floor_points(), 0.3, 20 + i);
    for (size_t j = 0; j < px_points.size(); ++j)
      obs.push_back({static_cast<int>(i), static_cast<int>(j), px_points[j]});
    const auto px_targets = project_all(cam, truth[i], target_truth, 0.3, 40 + i);
    for (size_t j = 0; j < px_targets.size(); ++j) {
      obs.push_back({static_cast<int>(i), static_cast<int>(floor_points().size() + j), px_targets[j]});
    }
    // Start: PnP from the reference points only.
    const auto pnp = solve_pnp(floor_points(), px_points, cam);
    cams.push_back({"cam" + std::to_string(i), cam, pnp.T_camera_map});
  }
  // One gross outlier (mis-detection), which the robust loss must absorb.
  obs[10].pixel += Eigen::Vector2d(50, 50);
  const auto res = refine_jointly(cams, points, obs);
  ASSERT_EQ(res.camera_rms_px.size(), 4u);
  double before = 0, after = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    const Eigen::Vector3d c_true = centres[i];
    before += (geo::invert(cams[i].T_camera_map).translation() - c_true).norm();
    after += (geo::invert(res.cameras[i].T_camera_map).translation() - c_true).norm();
    // Camera 0 holds the outlier: its RMS includes it (~10 px), the others stay at the noise level.
    if (i > 0) EXPECT_LT(res.camera_rms_px[i], 0.6);
  }
  EXPECT_LT(after, before);
  EXPECT_LT(after / 4, 0.01);
  for (size_t k = 0; k < target_truth.size(); ++k) {
    EXPECT_LT((res.points_map[floor_points().size() + k] - target_truth[k]).norm(), 0.01);
  }
  // No fixed point: the frame is free.
  auto all_free = points;
  for (auto& p : all_free) p.fixed = false;
  EXPECT_THROW(refine_jointly(cams, all_free, obs), std::invalid_argument);
}

TEST(HandEye, TsaiLenzRecoversCameraOnGripperSeed003Q2) {
  // Seed 003 q2(b): a stationary board seen from 3 gripper stations (2 motions), then more.
  const geo::Transform X = geo::make_transform(geo::rotation_from_angle_axis({0, 0.5, 0.5}, 25 * M_PI / 180),
                                               Eigen::Vector3d(-0.1, -0.2, 0.5));  // T_gripper_camera
  const geo::Transform T_base_target = geo::make_transform(geo::rotation_x(M_PI), Eigen::Vector3d(1.0, 0.3, 0.0));
  std::vector<geo::Transform> G, C;
  const std::vector<std::pair<Eigen::Vector3d, double>> motions{{{0, 0, 1}, 0.0},
                                                                {{0, 0, 1}, 60 * M_PI / 180},
                                                                {{1, 0.3, 0}, 30 * M_PI / 180},
                                                                {{0.2, 1, 0.4}, -40 * M_PI / 180}};
  for (size_t i = 0; i < motions.size(); ++i) {
    const geo::Transform g = geo::make_transform(geo::rotation_from_angle_axis(motions[i].first, motions[i].second),
                                                 Eigen::Vector3d(0.1 * i, -0.05 * i, 0.8 + 0.02 * i));
    G.push_back(g);
    C.push_back(geo::invert(X) * geo::invert(g) * T_base_target);  // T_camera_target
  }
  for (auto method : {HandEyeMethod::kTsai, HandEyeMethod::kPark, HandEyeMethod::kHoraud, HandEyeMethod::kDaniilidis}) {
    const auto three = calibrate_hand_eye({G.begin(), G.begin() + 3}, {C.begin(), C.begin() + 3}, method);
    EXPECT_LT(geo::rotation_angle_between(three.T_gripper_camera.linear(), X.linear()), 1e-6);
    EXPECT_LT((three.T_gripper_camera.translation() - X.translation()).norm(), 1e-6);
    EXPECT_LT(three.rms_translation_m, 1e-6);
  }
  const auto all = calibrate_hand_eye(G, C, hand_eye_method_from_name("tsai"));
  EXPECT_LT((all.T_gripper_camera.translation() - X.translation()).norm(), 1e-6);
  // Rotations about one axis only: degenerate.
  std::vector<geo::Transform> Gz, Cz;
  for (int i = 0; i < 3; ++i) {
    Gz.push_back(geo::make_transform(geo::rotation_z(0.3 * i), Eigen::Vector3d(0.1 * i, 0, 0)));
    Cz.push_back(geo::invert(X) * geo::invert(Gz.back()) * T_base_target);
  }
  EXPECT_THROW(calibrate_hand_eye(Gz, Cz), std::invalid_argument);
  EXPECT_THROW(hand_eye_method_from_name("magic"), std::invalid_argument);
}

// Weighted PnP: equal sigmas are plain least squares; a point with a huge sigma counts as absent;
// precise points mixed with noisy ones (known noise) beat the unweighted fit on average, and the
// weighted covariance predicts the error spread.
TEST(Pnp, WeightsByPixelSigma) {
  const auto cam = lab_camera();
  const auto T = look_at({4.0, -1.5, 2.6}, {1.5, 1.2, 0});
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) pts.emplace_back(0.6 * i, 0.6 * j, (i + j) % 3 == 0 ? 0.3 : 0.0);
  const size_t n_precise = 10;  // the first ten: 0.1 px; the others: 2 px
  std::vector<double> sigmas(pts.size(), 2.0);
  for (size_t k = 0; k < n_precise; ++k) sigmas[k] = 0.1;

  const auto px_exact = project_all(cam, T, pts, 0.0);
  const auto plain = solve_pnp(pts, project_all(cam, T, pts, 0.5, 3), cam);
  const auto equal = solve_pnp(pts, project_all(cam, T, pts, 0.5, 3), cam, {}, std::vector<double>(pts.size(), 0.7));
  EXPECT_LT((plain.camera_centre() - equal.camera_centre()).norm(), 1e-7);
  EXPECT_NEAR(plain.centre_covariance(0, 0), equal.centre_covariance(0, 0),
              1e-9 + 1e-6 * plain.centre_covariance(0, 0));

  auto px_outlier = project_all(cam, T, pts, 0.2, 4);
  px_outlier.back() += Eigen::Vector2d(40, -25);
  auto sig_outlier = std::vector<double>(pts.size(), 1.0);
  sig_outlier.back() = 1e6;
  const auto ignoring = solve_pnp(pts, px_outlier, cam, {}, sig_outlier);
  const auto without = solve_pnp({pts.begin(), pts.end() - 1}, {px_outlier.begin(), px_outlier.end() - 1}, cam);
  EXPECT_LT((ignoring.camera_centre() - without.camera_centre()).norm(), 1e-6);

  const Eigen::Vector3d C = geo::invert(T).translation();
  double ss_plain = 0, ss_weighted = 0, predicted = 0;
  const int trials = 40;
  for (int t = 0; t < trials; ++t) {
    std::mt19937 rng(100 + t);
    std::normal_distribution<double> unit(0, 1);
    std::vector<Eigen::Vector2d> px = px_exact;
    for (size_t k = 0; k < px.size(); ++k) px[k] += sigmas[k] * Eigen::Vector2d(unit(rng), unit(rng));
    ss_plain += (solve_pnp(pts, px, cam).camera_centre() - C).squaredNorm();
    const auto w = solve_pnp(pts, px, cam, {}, sigmas);
    ss_weighted += (w.camera_centre() - C).squaredNorm();
    predicted += w.centre_covariance.trace();
  }
  std::printf("centre rms error: plain %.2f mm, weighted %.2f mm (predicted %.2f mm)\n",
              std::sqrt(ss_plain / trials) * 1e3, std::sqrt(ss_weighted / trials) * 1e3,
              std::sqrt(predicted / trials) * 1e3);
  EXPECT_LT(ss_weighted, 0.5 * ss_plain);
  EXPECT_NEAR(std::sqrt(ss_weighted / predicted), 1.0, 0.35);
  EXPECT_THROW(solve_pnp(pts, px_exact, cam, {}, std::vector<double>(3, 1.0)), std::invalid_argument);
  EXPECT_THROW(solve_pnp(pts, px_exact, cam, {}, std::vector<double>(pts.size(), 0.0)), std::invalid_argument);
}

// The extrinsic_calibrator's rig assembly: camera choice, one entry per solution, the combined RMS,
// the joint refinement and the file errors.
TEST(RigCalibration, SelectAddRefineAndRms) {
  const std::vector<std::string> configured{"cam1", "cam2", "cam3"};
  EXPECT_EQ(*select_cameras(configured, {}), (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(*select_cameras(configured, {"cam3", "cam1"}), (std::vector<size_t>{0, 2}));
  EXPECT_FALSE(select_cameras(configured, {"cam1", "cam9"}));
  EXPECT_FALSE(select_cameras(configured, {"cam2", "cam2"}));

  const auto cam = lab_camera();
  const std::vector<Eigen::Vector3d> centres{{4, -1, 2.5}, {-1, -1.5, 2.6}};
  RigCalibration rc;
  EXPECT_EQ(rc.rms_px(), 0.0);
  for (size_t i = 0; i < centres.size(); ++i) {
    const auto T = look_at(centres[i], {1.5, 1.2, 0});
    CameraSolution sol;
    sol.points_map = floor_points();
    sol.pixels = project_all(cam, T, sol.points_map, 0.0);
    sol.sigmas_px.assign(sol.points_map.size(), 0.3);
    sol.pose = solve_pnp(sol.points_map, sol.pixels, cam);
    // A start off by a few centimetres, which the refinement must remove.
    sol.pose.T_camera_map = geo::make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.02, -0.03, 0.01)) * T;
    sol.pose.rms_px = 1.0 + i;
    sol.method = "points";
    if (i == 1) sol.notes = {"no board seen"};
    rc.add("cam" + std::to_string(i + 1), "", cam, sol);
  }
  ASSERT_EQ(rc.rig.size(), 2u);
  ASSERT_EQ(rc.report.size(), 2u);
  EXPECT_EQ(rc.rig[1].view.name, "cam2");
  EXPECT_EQ(rc.report[1].points, static_cast<int>(floor_points().size()));
  EXPECT_EQ(rc.notes, (std::vector<std::string>{"cam2: no board seen"}));
  EXPECT_NEAR(rc.rms_px(), std::sqrt((1.0 + 4.0) / 2), 1e-12);  // equal point counts
  rc.refine_jointly();
  for (size_t i = 0; i < centres.size(); ++i) {
    EXPECT_LT((rc.rig[i].view.T_map_camera.translation() - centres[i]).norm(), 1e-4);
    EXPECT_LT(rc.report[i].rms_px, 1e-3);
    EXPECT_EQ(rc.report[i].method, "points+joint");
  }

  try {
    read_reference_and_tags("/nonexistent/reference.yaml", "");
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("reference points file '/nonexistent/reference.yaml': ", 0), 0u) << e.what();
  }
  const std::string ref = std::string(MCL_SOURCE_DIR) + "/test/data/calib_reference_points.yaml";
  EXPECT_EQ(read_reference_and_tags(ref, "").ids.size(), 6u);
  try {
    read_reference_and_tags(ref, "/nonexistent/tags.yaml");
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("tags file '/nonexistent/tags.yaml': ", 0), 0u) << e.what();
  }
}

// What the calibrator tells about a calibration: each camera's centre sd (an uncertain camera is
// warned about, naming it and what to add), the RMS refusal, the distance-matrix fit, the shared
// targets that turn the joint refinement on, and the real camera names in the saved file.
TEST(RigCalibration, QualityReportAndWarnings) {
  const auto cam = lab_camera();  // camera_name empty, as from a camera_info message
  const std::vector<Eigen::Vector3d> centres{{4, -1, 2.5}, {-1, -1.5, 2.6}};
  const std::vector<double> noise_px{0.2, 3.0};
  RigCalibration rc;
  std::vector<double> errors_m;
  for (size_t i = 0; i < centres.size(); ++i) {
    const auto T = look_at(centres[i], {1.5, 1.2, 0});
    CameraSolution sol;
    sol.points_map = floor_points();
    sol.pixels = project_all(cam, T, sol.points_map, noise_px[i], 7 + i);
    sol.sigmas_px.assign(sol.points_map.size(), noise_px[i]);
    sol.pose = solve_pnp(sol.points_map, sol.pixels, cam);
    sol.method = "points";
    errors_m.push_back((sol.pose.camera_centre() - centres[i]).norm());
    rc.add("cam" + std::to_string(i + 1), "", cam, sol);
  }
  ASSERT_EQ(rc.report.size(), 2u);
  std::printf("centre sd %.1f / %.1f mm, actual error %.1f / %.1f mm\n", rc.report[0].centre_sd_m * 1e3,
              rc.report[1].centre_sd_m * 1e3, errors_m[0] * 1e3, errors_m[1] * 1e3);
  // The sd is the covariance's: 15x the pixel noise gives a much larger one (and error).
  EXPECT_GT(rc.report[1].centre_sd_m, 5.0 * rc.report[0].centre_sd_m);
  EXPECT_GT(errors_m[1], errors_m[0]);
  EXPECT_EQ(rc.rig[1].calibration.camera_name, "cam2");

  CalibrationBounds bounds;
  bounds.max_rms_px = 10.0;
  bounds.max_centre_sd_m = std::sqrt(rc.report[0].centre_sd_m * rc.report[1].centre_sd_m);
  EXPECT_EQ(rc.rms_problem(bounds), "");
  auto warnings = rc.quality_warnings(bounds);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].rfind("cam2: centre sd ", 0), 0u) << warnings[0];
  EXPECT_NE(warnings[0].find("board or AprilTags"), std::string::npos) << warnings[0];

  bounds.max_rms_px = 0.5 * (rc.report[0].rms_px + rc.report[1].rms_px);
  const std::string refusal = rc.rms_problem(bounds);
  EXPECT_EQ(refusal.rfind("cam2: reprojection RMS ", 0), 0u) << refusal;
  EXPECT_NE(refusal.find("~max_rms_px"), std::string::npos) << refusal;

  // A distance matrix fitting worse than the bound is a warning too; coordinates never are.
  rc.reference_fit = {true, 0.012, 0.03};
  warnings = rc.quality_warnings(bounds);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[1].find("12.0 mm RMS (largest 30.0 mm)"), std::string::npos) << warnings[1];
  rc.reference_fit.from_distances = false;
  EXPECT_EQ(rc.quality_warnings(bounds).size(), 1u);

  EXPECT_TRUE(rc.cameras_share_targets());
  RigCalibration apart;
  for (size_t i = 0; i < 2; ++i) {
    CameraSolution sol = rc.solutions[i];
    for (auto& p : sol.points_map) p.x() += 10.0 * i;
    apart.add(rc.report[i].camera, "", cam, sol);
  }
  EXPECT_FALSE(apart.cameras_share_targets());

  // The saved file: the camera names, the per-camera sd and the fit, and still a rig file.
  rc.reference_fit = {true, 0.0021, 0.0043};
  const std::string yaml = extrinsics_to_yaml(rc.rig, rc.report, rc.reference_fit);
  EXPECT_NE(yaml.find("camera_name: cam1"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("camera_name: cam2"), std::string::npos) << yaml;
  EXPECT_EQ(yaml.find("camera_name: camera"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("reference_fit: {from_distances: true, rms_m: 0.0021, max_m: 0.0043}"), std::string::npos)
      << yaml;
  EXPECT_NE(yaml.find("centre_sd_m: "), std::string::npos) << yaml;
  const auto back = geo::parse_camera_rig_yaml(yaml, ".");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].calibration.camera_name, "cam2");
}
