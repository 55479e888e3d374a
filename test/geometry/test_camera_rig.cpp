// cams.yaml round trip and errors, ObservationSet -> fix, the approximate-time synchronizer, and
// `mcloc triangulate` run as a user runs it.
#include "../common/run_mcloc.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

using namespace mcl::geometry;
namespace fs = std::filesystem;

namespace {

mcl::camera::CameraCalibration lab_calibration(const std::string& name) {
  mcl::camera::CameraCalibration c;
  c.camera_name = name;
  c.width = 1280;
  c.height = 720;
  c.K << 910, 0, 641.2, 0, 905, 358.7, 0, 0, 1;
  c.D = {-0.11, 0.04, 0.0008, -0.0004, 0.0};
  c.set_monocular_projection();
  return c;
}

std::vector<RigCamera> lab_rig(int n) {
  std::vector<RigCamera> rig;
  const Eigen::Vector3d centre(3.0, 2.5, 0.3);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.4;
    RigCamera rc;
    rc.calibration = lab_calibration("cam" + std::to_string(i + 1));
    rc.view.name = rc.calibration.camera_name;
    rc.view.camera = rc.calibration.pinhole();
    rc.frame_id = rc.view.name + "_optical";
    rc.view.T_map_camera = look_at(centre + Eigen::Vector3d(3.4 * std::cos(a), 3.4 * std::sin(a), 2.1), centre);
    rig.push_back(rc);
  }
  return rig;
}

mcl::detect::ObservationSet observe(const RigCamera& rc, const Eigen::Vector3d& X, double stamp_s) {
  mcl::detect::ObservationSet s;
  s.stamp_s = stamp_s;
  s.camera_name = rc.view.name;
  s.frame_id = rc.frame_id;
  s.image_width = 1280;
  s.image_height = 720;
  s.detector = "blob";
  mcl::detect::Observation o;
  o.class_name = "orange";
  o.pixel = *rc.view.camera.project(invert(rc.view.T_map_camera) * X);
  o.covariance_px2 = Eigen::Matrix2d::Identity() * 0.25;
  s.observations.push_back(o);
  return s;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("mcl_geometry_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(CameraRig, YamlRoundTripKeepsPosesCalibrationAndCovariance) {
  auto rig = lab_rig(3);
  rig[1].view.pose_covariance.diagonal() << 1e-6, 2e-6, 3e-6, 1e-7, 2e-7, 3e-7;
  const auto back = parse_camera_rig_yaml(camera_rig_to_yaml(rig));
  ASSERT_EQ(back.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].view.name, rig[i].view.name);
    EXPECT_EQ(back[i].frame_id, rig[i].frame_id);
    EXPECT_LT((back[i].view.T_map_camera.matrix() - rig[i].view.T_map_camera.matrix()).norm(), 1e-12);
    EXPECT_LT((back[i].calibration.K - rig[i].calibration.K).norm(), 1e-9);
    EXPECT_EQ(back[i].calibration.D, rig[i].calibration.D);
    EXPECT_LT((back[i].view.pose_covariance - rig[i].view.pose_covariance).norm(), 1e-18);
  }
}

TEST(CameraRig, CameraInfoPathIsRelativeToTheRigFile) {
  const fs::path dir = temp_dir("relpath");
  mcl::camera::write_camera_info_file((dir / "cam1.yaml").string(), lab_calibration("cam1"));
  std::ofstream(dir / "cams.yaml") << "cameras:\n  - name: cam1\n    camera_info: cam1.yaml\n"
                                      "    T_map_camera: {translation: [1, 2, 3], rotation: [0, 0, 0, 1]}\n";
  const auto rig = read_camera_rig_file((dir / "cams.yaml").string());
  ASSERT_EQ(rig.size(), 1u);
  EXPECT_EQ(rig[0].frame_id, "cam1_optical");
  EXPECT_DOUBLE_EQ(rig[0].view.camera.fx(), 910);
  EXPECT_DOUBLE_EQ(rig[0].view.T_map_camera.translation().y(), 2);
  fs::remove_all(dir);
}

TEST(CameraRig, ErrorsNameTheCameraAndTheKey) {
  auto expect_error = [](const std::string& yaml, const std::string& needle) {
    try {
      parse_camera_rig_yaml(yaml);
      ADD_FAILURE() << "no error for: " << yaml;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("cameras: []", "non-empty list 'cameras'");
  expect_error("cameras:\n  - camera_info: x.yaml", "missing 'name'");
  expect_error("cameras:\n  - name: a\n    T_map_camera: {translation: [0,0,0], rotation: [0,0,0,1]}",
               "(a): needs 'camera_info'");
  expect_error("cameras:\n  - name: b\n    camera_info: /nonexistent/b.yaml", "(b)");
  const std::string calib = camera_rig_to_yaml({lab_rig(1)[0]});
  std::string bad_q = calib;
  const size_t at = bad_q.find("rotation: [");
  bad_q.replace(at, bad_q.find(',', at) - at, "rotation: [2");  // first component 2: not unit
  expect_error(bad_q, "not unit");
}

TEST(CameraRig, FixFromObservationSetsWithADistractorBlob) {
  const auto rig = lab_rig(4);
  const auto views = views_of(rig);
  const Eigen::Vector3d X(3.3, 2.2, 0.3);
  std::vector<std::optional<mcl::detect::ObservationSet>> sets(4);
  for (int i = 0; i < 4; ++i) sets[i] = observe(rig[i], X, 1.0);
  // Camera 2 also sees an orange cone elsewhere and a green blob at the target's pixel.
  auto cone = observe(rig[2], {1.5, 3.5, 0.2}, 1.0).observations[0];
  sets[2]->observations.insert(sets[2]->observations.begin(), cone);
  auto green = sets[2]->observations[1];
  green.class_name = "green";
  green.pixel += Eigen::Vector2d(40, 0);
  sets[2]->observations.push_back(green);
  TargetSelector orange;
  orange.class_name = "orange";
  const auto r = fix_from_observation_sets(views, sets, orange, {});
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.used_cameras.size(), 4u);
  EXPECT_LT((r.position_map - X).norm(), 1e-8);
  sets[1].reset();
  sets[3].reset();
  sets[2].reset();
  const auto one = fix_from_observation_sets(views, sets, orange, {});
  EXPECT_FALSE(one.ok);
  EXPECT_NE(one.error.find("at least 2"), std::string::npos) << one.error;
}

TEST(ObservationSynchronizer, GroupsByStampReleasesOnTimeoutAndCountsStale) {
  const auto rig = lab_rig(3);
  ObservationSynchronizer sync(3, 0.03, 0.2);
  ObservationSynchronizer::Compensation grouping_only;  // the grouping alone (compensation: below)
  grouping_only.enabled = false;
  sync.set_compensation(grouping_only);
  const Eigen::Vector3d X(3, 2.5, 0.3);
  // Frame at t=1.0 from all three (jittered by up to 12 ms): released as soon as complete.
  EXPECT_TRUE(sync.push(0, observe(rig[0], X, 1.000)));
  EXPECT_TRUE(sync.push(1, observe(rig[1], X, 1.012)));
  EXPECT_TRUE(sync.pop_ready().empty());
  EXPECT_TRUE(sync.push(2, observe(rig[2], X, 0.995)));
  auto groups = sync.pop_ready();
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_DOUBLE_EQ(groups[0].stamp_s, 0.995);
  EXPECT_EQ(groups[0].missing, 0);
  // Frame at t=1.1: camera 2 silent; released only once a message > 1.1 + 0.2 arrives.
  sync.push(0, observe(rig[0], X, 1.100));
  sync.push(1, observe(rig[1], X, 1.101));
  sync.push(0, observe(rig[0], X, 1.200));
  EXPECT_TRUE(sync.pop_ready().empty());
  sync.push(0, observe(rig[0], X, 1.310));
  groups = sync.pop_ready();
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_EQ(groups[0].missing, 1);
  EXPECT_FALSE(groups[0].sets[2].has_value());
  EXPECT_DOUBLE_EQ(groups[0].sets[1]->stamp_s, 1.101);
  // Camera 2's frame for t=1.1 arrives late: stale, counted, no effect.
  EXPECT_FALSE(sync.push(2, observe(rig[2], X, 1.098)));
  EXPECT_EQ(sync.stale_count(), 1);
  EXPECT_FALSE(sync.push(7, observe(rig[2], X, 2.0)));  // no such camera
  const auto rest = sync.flush();
  ASSERT_EQ(rest.size(), 2u);  // 1.2 and 1.31, camera 0 only
  EXPECT_EQ(sync.missing_count(), 1 + 2 + 2);
}

TEST(ObservationSynchronizer, MovesLaterMembersToTheGroupsInstant) {
  // A marker moving at 0.5 m/s; camera 0 exposes at 0.0, 0.1, ...; camera 1 20 ms later and stamps
  // on its own clock 30 ms ahead (offset +0.03); camera 2 40 ms later. Compensated, every member
  // of a group must be where the marker was at the group's instant, and the fix on the truth there.
  const auto rig = lab_rig(3);
  const auto marker = [](double t) { return Eigen::Vector3d(2.0 + 0.5 * t, 2.5, 0.3); };
  ObservationSynchronizer sync(3, 0.05, 0.2);
  sync.set_time_offset(1, 0.03);
  const double lag[3] = {0.0, 0.02, 0.04}, stamp_offset[3] = {0.0, 0.03, 0.0};
  std::vector<ObservationSynchronizer::Group> groups;
  for (int k = 0; k < 6; ++k)
    for (int c = 0; c < 3; ++c) {
      const double exposure = 0.1 * k + lag[c];
      auto set = observe(rig[c], marker(exposure), exposure);
      set.stamp_s = exposure + stamp_offset[c];
      ASSERT_TRUE(sync.push(c, set));
      for (auto& g : sync.pop_ready()) groups.push_back(std::move(g));
    }
  ASSERT_EQ(groups.size(), 6u);
  // The first group: cameras 1 and 2 have no earlier frame to interpolate from: left out, counted.
  EXPECT_EQ(groups[0].uncompensated, 2);
  EXPECT_FALSE(groups[0].sets[1].has_value());
  for (size_t g = 1; g < groups.size(); ++g) {
    const double t = 0.1 * static_cast<double>(g);
    EXPECT_NEAR(groups[g].stamp_s, t, 1e-9);
    EXPECT_EQ(groups[g].uncompensated, 0);
    EXPECT_NEAR(groups[g].member_stamps_s[2], t + 0.04, 1e-9);  // the member's own exposure
    std::vector<std::optional<mcl::detect::ObservationSet>> sets = groups[g].sets;
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(sets[c].has_value()) << "group " << g << " camera " << c;
      EXPECT_NEAR(sets[c]->stamp_s, t, 1e-9);
      const auto truth_px = observe(rig[c], marker(t), t).observations[0].pixel;
      EXPECT_LT((sets[c]->observations[0].pixel - truth_px).norm(), 0.02) << "group " << g << " camera " << c;
    }
    const auto fix = fix_from_observation_sets(views_of(rig), sets, TargetSelector{"orange", {}}, {});
    ASSERT_TRUE(fix.ok) << fix.error;
    EXPECT_LT((fix.position_map - marker(t)).norm(), 2e-4);
  }
  EXPECT_EQ(sync.uncompensated_count(), 2);

  // Without compensation the same frames give a fix where no camera saw the marker.
  ObservationSynchronizer raw(3, 0.05, 0.2);
  ObservationSynchronizer::Compensation off;
  off.enabled = false;
  raw.set_compensation(off);
  raw.set_time_offset(1, 0.03);
  for (int c = 0; c < 3; ++c) {
    const double exposure = 0.5 + lag[c];
    auto set = observe(rig[c], marker(exposure), exposure);
    set.stamp_s = exposure + stamp_offset[c];
    raw.push(c, set);
  }
  const auto plain = raw.flush();
  ASSERT_EQ(plain.size(), 1u);
  const auto off_fix = fix_from_observation_sets(views_of(rig), plain[0].sets, TargetSelector{"orange", {}}, {});
  ASSERT_TRUE(off_fix.ok);
  EXPECT_GT((off_fix.position_map - marker(0.5)).norm(), 0.005);
  EXPECT_THROW(sync.set_time_offset(0, NAN), std::invalid_argument);
}

TEST(McLocTriangulate, FixesMatchTheTruthAndReportTooFewCameras) {
  const fs::path dir = temp_dir("cli");
  auto rig = lab_rig(4);
  // Camera 1 by file path, the others inline.
  mcl::camera::write_camera_info_file((dir / "cam1.yaml").string(), rig[0].calibration);
  YAML::Node yaml = YAML::Load(camera_rig_to_yaml(rig));
  yaml["cameras"][0].remove("calibration");
  yaml["cameras"][0]["camera_info"] = "cam1.yaml";
  std::ofstream(dir / "cams.yaml") << yaml;
  nlohmann::json sets = nlohmann::json::array();
  const std::vector<Eigen::Vector3d> truth{{3.1, 2.4, 0.3}, {3.4, 2.0, 0.32}, {2.7, 2.9, 0.28}};
  for (size_t k = 0; k < truth.size(); ++k)
    for (const auto& rc : rig) sets.push_back(observe(rc, truth[k], 0.1 * k));
  sets.push_back(observe(rig[0], truth[0], 0.5));  // a lone camera: no fix
  std::ofstream(dir / "obs.json") << sets.dump();

  const auto r =
      run_mcloc("triangulate --cameras " + (dir / "cams.yaml").string() + " --json " + (dir / "obs.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.at("fixes").size(), 4u);
  EXPECT_EQ(j.at("fixes_ok"), 3);
  for (size_t k = 0; k < truth.size(); ++k) {
    const auto& f = j["fixes"][k];
    ASSERT_TRUE(f.at("ok").get<bool>()) << f.dump();
    const auto p = f.at("position_m").get<std::vector<double>>();
    EXPECT_LT((Eigen::Vector3d(p[0], p[1], p[2]) - truth[k]).norm(), 1e-8);
    EXPECT_EQ(f.at("used_cameras").size(), 4u);
    EXPECT_GT(f.at("covariance_m2")[0].get<double>(), 0);
  }
  EXPECT_FALSE(j["fixes"][3].at("ok").get<bool>());
  EXPECT_NE(j["fixes"][3].at("error").get<std::string>().find("at least 2"), std::string::npos);

  // Fixed height: z is the given value.
  const auto h = run_mcloc("triangulate --cameras " + (dir / "cams.yaml").string() + " --observations " +
                           (dir / "obs.json").string() + " --fixed-height 0.3 --json");
  ASSERT_EQ(h.exit_code, 0);
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(h.out)["fixes"][0]["position_m"][2].get<double>(), 0.3);

  // Bad rig file: exit 1 with a JSON error naming the problem.
  std::ofstream(dir / "bad.yaml") << "cameras: 3\n";
  const auto bad =
      run_mcloc("triangulate --cameras " + (dir / "bad.yaml").string() + " --json " + (dir / "obs.json").string());
  EXPECT_EQ(bad.exit_code, 1);
  const auto bj = nlohmann::json::parse(bad.out);
  EXPECT_FALSE(bj.at("ok").get<bool>());
  EXPECT_NE(bj.at("error").get<std::string>().find("cameras"), std::string::npos);
  EXPECT_EQ(run_mcloc("triangulate --cameras " + (dir / "cams.yaml").string()).exit_code, 2);
  fs::remove_all(dir);
}
