// cams.yaml round trip and errors, ObservationSet -> fix, the approximate-time synchronizer, and
// `mcloc triangulate` run as a user runs it.
#include "../common/lab_rig.hpp"
#include "../common/run_mcloc.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

using namespace mcl::geometry;
using mcl::test::lab_rig;
using mcl::test::observe;
namespace fs = std::filesystem;

namespace {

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
  mcl::camera::write_camera_info_file((dir / "cam1.yaml").string(), mcl::test::lab_calibration("cam1"));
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
