// The rig solver on synthetic views with known truth: cameras on a ring around a waved board,
// corners projected through each camera's true intrinsics with pixel noise. Checks that the
// bundle adjustment recovers the rig from perturbed intrinsics, that the intrinsics are estimated
// when none are given, that a chessboard's turned corner order is resolved, and that a camera that
// shares no instant is named while the rest are solved.
#include "multicam_localization/calib/rig_solver.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <Eigen/Geometry>

#include <random>

using namespace mcl::calib;
using mcl::geometry::Transform;

namespace {

struct TrueCamera {
  mcl::camera::CameraCalibration calib;
  Transform T_ref_camera;  // truth
};

mcl::camera::CameraCalibration make_calib(const std::string& name, double fx, double k1) {
  mcl::camera::CameraCalibration c;
  c.camera_name = name;
  c.width = 1280, c.height = 720;
  c.K << fx, 0, 641.5, 0, fx * 1.001, 358.0, 0, 0, 1;
  c.D = {k1, 0.02, 0.0005, -0.0003, 0.0};
  c.set_monocular_projection();
  return c;
}

// A camera at `eye` looking at `target`, optical axes (z forward, y down), in the world frame.
Transform look(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Transform T = Transform::Identity();
  T.linear().col(0) = x, T.linear().col(1) = y, T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

struct Scenario {
  std::vector<TrueCamera> truth;       // T_ref_camera relative to camera 0
  std::vector<RigCameraInput> inputs;  // given intrinsics perturbed, or none
  std::vector<RigView> views;
};

// `count` cameras on a 3 m ring at 2.2 m height around a board waved at 1-1.8 m; instants
// board poses; each camera keeps the views where the board faces it and every seen corner is in
// the image (ChArUco/AprilGrid: corners outside are dropped, a partial view).
Scenario make_scenario(const TargetSpec& target, int count, int instants, double noise_px, unsigned seed,
                       double spread_rad = 2 * M_PI) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<Transform> T_world_camera;
  Scenario s;
  for (int c = 0; c < count; ++c) {
    const double a = spread_rad * c / (spread_rad < 2 * M_PI ? std::max(1, count - 1) : count) + 0.3;
    T_world_camera.push_back(look({2.5 * std::cos(a), 2.5 * std::sin(a), 2.2}, {0, 0, 1.2}));
    TrueCamera t{make_calib("cam" + std::to_string(c + 1), 880 + 40 * c, -0.12 + 0.03 * c), Transform::Identity()};
    s.truth.push_back(t);
  }
  for (int c = 0; c < count; ++c) s.truth[c].T_ref_camera = T_world_camera[0].inverse() * T_world_camera[c];
  const auto object = target.object_points();
  Eigen::Vector3d centre_board = Eigen::Vector3d::Zero();
  for (const auto& p : object) centre_board += Eigen::Vector3d(p.x, p.y, p.z);
  centre_board /= object.size();
  for (int k = 0; k < instants; ++k) {
    // Board centre on a person-height path, facing a random camera with a random tilt.
    const double phase = 2 * M_PI * k / instants;
    const Eigen::Vector3d centre(0.9 * std::cos(phase) + 0.3 * uni(rng), 0.9 * std::sin(2 * phase) + 0.3 * uni(rng),
                                 1.3 + 0.4 * uni(rng));
    const int facing = k % count;
    const Eigen::Vector3d to_cam = (T_world_camera[facing].translation() - centre).normalized();
    // Board z: into the board for chessboard/ChArUco (away from the viewer), out of it for AprilGrid.
    const Eigen::Vector3d z = target.kind == TargetKind::aprilgrid ? to_cam : Eigen::Vector3d(-to_cam);
    Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z).normalized();
    Eigen::Matrix3d R;
    R.col(0) = x, R.col(1) = z.cross(x), R.col(2) = z;
    R = Eigen::AngleAxisd(0.7 * uni(rng), Eigen::Vector3d::UnitX()).toRotationMatrix() *
        Eigen::AngleAxisd(0.7 * uni(rng), Eigen::Vector3d::UnitY()).toRotationMatrix() *
        Eigen::AngleAxisd(0.7 * uni(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
    Eigen::Matrix3d Rb = R;  // board axes in world (tilted)
    Transform T_world_board = Transform::Identity();
    T_world_board.linear() = Rb;
    T_world_board.translation() = centre - Rb * centre_board;
    for (int c = 0; c < count; ++c) {
      const Transform T_camera_board = T_world_camera[c].inverse() * T_world_board;
      const Eigen::Vector3d n_cam = T_camera_board.linear().col(2);
      const Eigen::Vector3d o_cam = T_camera_board.translation();
      // Seen from the front: the board's printed side faces the camera.
      const double facing_dot = target.kind == TargetKind::aprilgrid ? -n_cam.dot(o_cam) : n_cam.dot(o_cam);
      if (facing_dot <= 0.2 * o_cam.norm()) continue;
      std::vector<cv::Point3f> cam_pts;
      for (const auto& p : object) {
        const Eigen::Vector3d q = T_camera_board * Eigen::Vector3d(p.x, p.y, p.z);
        cam_pts.emplace_back(q.x(), q.y(), q.z());
      }
      std::vector<cv::Point2f> px;
      cv::Matx33d K;
      cv::eigen2cv(s.truth[c].calib.K, K);
      cv::projectPoints(cam_pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, s.truth[c].calib.D, px);
      RigView v;
      v.camera = c;
      v.instant = k;
      bool all_in = true;
      for (size_t i = 0; i < px.size(); ++i) {
        const bool in = px[i].x > 5 && px[i].y > 5 && px[i].x < 1275 && px[i].y < 715;
        all_in = all_in && in;
        if (!in) continue;
        v.view.ids.push_back(static_cast<int>(i));
        v.view.pixels.emplace_back(px[i].x + noise(rng), px[i].y + noise(rng));
      }
      if (target.kind == TargetKind::chessboard && !all_in) continue;
      if (v.view.ids.size() < 8) continue;
      s.views.push_back(v);
    }
  }
  for (int c = 0; c < count; ++c) s.inputs.push_back({s.truth[c].calib.camera_name, cv::Size(1280, 720), std::nullopt});
  return s;
}

double angle_deg(const Transform& a, const Transform& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
}

}  // namespace

TEST(RigSolver, BundleAdjustmentRecoversAPerturbedRig) {
  const auto target = TargetSpec::parse("charuco:8x6:0.08:0.06:DICT_4X4_1000");
  auto s = make_scenario(target, 4, 160, 0.2, 1);
  // Given intrinsics 1.5 % off in focal length, 4 px off in the principal point, k1 off by 0.02.
  for (int c = 0; c < 4; ++c) {
    auto cal = s.truth[c].calib;
    cal.K(0, 0) *= 1.015, cal.K(1, 1) *= 0.99, cal.K(0, 2) += 4, cal.K(1, 2) -= 3;
    cal.D[0] += 0.02;
    s.inputs[c].intrinsics = cal;
  }
  // Without refinement the focal error moves every camera by centimetres...
  const auto fixed = solve_rig(s.inputs, s.views, target);
  RigSolveOptions opt;
  opt.refine_intrinsics = true;
  const auto sol = solve_rig(s.inputs, s.views, target, opt);
  ASSERT_EQ(sol.reference, 0);
  EXPECT_TRUE(sol.errors.empty()) << sol.errors.front();
  EXPECT_LT(sol.rms_px, 0.3);
  EXPECT_GT(fixed.rms_px, 2 * sol.rms_px);
  for (int c = 0; c < 4; ++c) {
    const auto& r = sol.cameras[c];
    ASSERT_TRUE(r.solved) << r.error;
    EXPECT_GT(r.views, 20) << r.name;
    const double dt = (r.T_ref_camera.translation() - s.truth[c].T_ref_camera.translation()).norm();
    const double dt_fixed =
        (fixed.cameras[c].T_ref_camera.translation() - s.truth[c].T_ref_camera.translation()).norm();
    const double da = angle_deg(r.T_ref_camera, s.truth[c].T_ref_camera);
    std::printf(
        "%s: %d views, rms %.3f px, |dt| %.3f mm (sd %.3f %.3f %.3f mm; %.1f mm unrefined), angle %.4f deg, fx %.2f "
        "(true %.2f)\n",
        r.name.c_str(), r.views, r.rms_px, dt * 1e3, r.translation_sd_m.x() * 1e3, r.translation_sd_m.y() * 1e3,
        r.translation_sd_m.z() * 1e3, dt_fixed * 1e3, da, r.calibration.K(0, 0), s.truth[c].calib.K(0, 0));
    // ... refined, the focal length is back within 0.2 % and the principal point within 3 px;
    // what remains of the pose error is the intrinsics' own uncertainty (sd below).
    EXPECT_NEAR(r.calibration.K(0, 0) / s.truth[c].calib.K(0, 0), 1.0, 0.002) << r.name;
    EXPECT_NEAR(r.calibration.K(0, 2), s.truth[c].calib.K(0, 2), 3.0) << r.name;
    EXPECT_NEAR(r.calibration.K(1, 2), s.truth[c].calib.K(1, 2), 3.0) << r.name;
    if (c == 0) continue;
    EXPECT_LT(dt, 0.015) << r.name;
    EXPECT_LT(dt, 0.5 * dt_fixed) << r.name;
    EXPECT_LT(da, 0.25) << r.name;
    // The stated uncertainty is honest: the error is within 4 sd on each axis (and sd > 0).
    for (int i = 0; i < 3; ++i) {
      EXPECT_GT(r.translation_sd_m[i], 0.0);
      EXPECT_LT(std::abs(r.T_ref_camera.translation()[i] - s.truth[c].T_ref_camera.translation()[i]),
                4 * r.translation_sd_m[i] + 1e-5)
          << r.name << " axis " << i;
    }
  }
}

TEST(RigSolver, EstimatesIntrinsicsAndResolvesTurnedChessboardsAndRemovesOutlierViews) {
  const auto target = TargetSpec::parse("chessboard:9x6:0.06");
  auto s = make_scenario(target, 3, 240, 0.15, 2, M_PI / 2);
  // A chessboard is found without identity: turn every third view's corner order by 180 degrees.
  const auto turned = target.rotated_ids();
  for (size_t i = 0; i < s.views.size(); i += 3) {
    auto& v = s.views[i].view;
    std::vector<std::pair<int, cv::Point2f>> p;
    for (size_t k = 0; k < v.ids.size(); ++k) p.emplace_back(turned[v.ids[k]], v.pixels[k]);
    std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t k = 0; k < p.size(); ++k) v.ids[k] = p[k].first, v.pixels[k] = p[k].second;
  }
  // Two corrupted views (a wrong detection): shifted by 15 px.
  for (size_t i : {size_t(5), size_t(17)})
    for (auto& px : s.views[i].view.pixels) px.x += 15;
  const auto sol = solve_rig(s.inputs, s.views, target);
  EXPECT_TRUE(sol.errors.empty());
  int rejected = 0;
  for (const auto& v : sol.view_residuals) rejected += v.rejected;
  EXPECT_GE(rejected, 2);
  EXPECT_LE(rejected, 6);
  EXPECT_LT(sol.rms_px, 0.25);
  for (int c = 0; c < 3; ++c) {
    const auto& r = sol.cameras[c];
    ASSERT_TRUE(r.solved) << r.error;
    EXPECT_TRUE(r.intrinsics_estimated);
    EXPECT_NEAR(r.calibration.K(0, 0) / s.truth[c].calib.K(0, 0), 1.0, 0.003) << r.name;
    // Intrinsics estimated per camera and then held: their error (not the noise) limits the pose.
    EXPECT_LT((r.T_ref_camera.translation() - s.truth[c].T_ref_camera.translation()).norm(), 0.025) << r.name;
    EXPECT_LT(angle_deg(r.T_ref_camera, s.truth[c].T_ref_camera), 0.3) << r.name;
  }
}

TEST(RigSolver, AnUnconnectedCameraIsNamedAndTheOthersAreSolved) {
  const auto target = TargetSpec::parse("aprilgrid:6x6:0.06:0.3");
  auto s = make_scenario(target, 4, 160, 0.2, 3);
  // cam3 (index 2) keeps none of its shared instants: each of its views moves to an instant of its own.
  std::vector<RigView> views;
  int cam3_views = 0;
  for (auto v : s.views) {
    if (v.camera == 2) v.instant = 100000 + cam3_views++;
    views.push_back(v);
  }
  ASSERT_GE(cam3_views, 4);
  const auto sol = solve_rig(s.inputs, views, target);
  ASSERT_EQ(sol.errors.size(), 1u);
  EXPECT_NE(sol.errors[0].find("'cam3'"), std::string::npos) << sol.errors[0];
  EXPECT_NE(sol.errors[0].find("shares no board instant"), std::string::npos) << sol.errors[0];
  EXPECT_FALSE(sol.cameras[2].solved);
  for (int c : {0, 1, 3}) {
    ASSERT_TRUE(sol.cameras[c].solved) << sol.cameras[c].error;
    EXPECT_LT((sol.cameras[c].T_ref_camera.translation() - s.truth[c].T_ref_camera.translation()).norm(), 0.025);
  }
}

TEST(RigSolver, RefusesWhenNoTwoCamerasShareAnInstant) {
  const auto target = TargetSpec::parse("aprilgrid:6x6:0.06:0.3");
  auto s = make_scenario(target, 2, 80, 0.2, 4);
  for (auto& v : s.views) v.instant = v.instant * 2 + v.camera;
  EXPECT_THROW(solve_rig(s.inputs, s.views, target), std::invalid_argument);
}

TEST(RigSolver, WithTheTrueIntrinsicsThePosesAreWithinTheirUncertainty) {
  const auto target = TargetSpec::parse("charuco:8x6:0.08:0.06:DICT_4X4_1000");
  auto s = make_scenario(target, 4, 160, 0.2, 1);
  for (int c = 0; c < 4; ++c) s.inputs[c].intrinsics = s.truth[c].calib;
  const auto sol = solve_rig(s.inputs, s.views, target);
  for (int c = 1; c < 4; ++c) {
    const auto& r = sol.cameras[c];
    ASSERT_TRUE(r.solved) << r.error;
    const double dt = (r.T_ref_camera.translation() - s.truth[c].T_ref_camera.translation()).norm();
    std::printf("%s exact intrinsics: |dt| %.3f mm (sd %.3f %.3f %.3f mm), angle %.4f deg (sd %.4f %.4f %.4f)\n",
                r.name.c_str(), dt * 1e3, r.translation_sd_m.x() * 1e3, r.translation_sd_m.y() * 1e3,
                r.translation_sd_m.z() * 1e3, angle_deg(r.T_ref_camera, s.truth[c].T_ref_camera), r.rotation_sd_deg.x(),
                r.rotation_sd_deg.y(), r.rotation_sd_deg.z());
    EXPECT_LT(dt, 1e-3);
    EXPECT_LT(angle_deg(r.T_ref_camera, s.truth[c].T_ref_camera), 0.02);
    for (int i = 0; i < 3; ++i)
      EXPECT_LT(std::abs(r.T_ref_camera.translation()[i] - s.truth[c].T_ref_camera.translation()[i]),
                4 * r.translation_sd_m[i] + 1e-5);
  }
}
