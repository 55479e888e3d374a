// mcloc as a user runs it: the real executable, its exit codes and its JSON.
#include "multicam_localization/camera/camera_info.hpp"

#include "../common/run_mcloc.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>

#include <array>
#include <cstdio>
#include <fstream>
#include <memory>

namespace {

McLocRun run(const std::string& args) { return run_mcloc(args); }

}  // namespace

TEST(Mcloc, Version) {
  const auto r = run("version --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("name"), "multicam_localization");
  EXPECT_FALSE(j.at("version").get<std::string>().empty());
}

TEST(Mcloc, HelpAndUsageErrors) {
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("project --help").exit_code, 0);
  EXPECT_EQ(run("no-such-command").exit_code, 2);
  EXPECT_EQ(run("project --json").exit_code, 2);  // missing --camera
  EXPECT_EQ(run("project --bogus-option 1").exit_code, 2);
}

TEST(Mcloc, ProjectMatchesOpenCV) {
  mcl::camera::CameraCalibration c;
  c.camera_name = "cam1";
  c.width = 1280;
  c.height = 720;
  c.K << 1255, 0, 641, 0, 1250, 359, 0, 0, 1;
  c.D = {-0.21, 0.05, 0.001, -0.0005, 0.01};
  c.set_monocular_projection();
  const std::string dir = ::testing::TempDir();
  const std::string cam_path = dir + "/mcloc_cam.yaml", pts_path = dir + "/mcloc_pts.json";
  mcl::camera::write_camera_info_file(cam_path, c);
  std::ofstream(pts_path) << "[[0.1, 0.2, 2.0], [-0.5, 0.3, 3.0], [0, 0, -1]]";

  const auto r =
      run("project --camera " + cam_path + " --points " + pts_path + " --rvec 0.1,-0.2,0.05 --tvec 0.2,0,0.5 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.at("pixels").size(), 3u);

  std::vector<cv::Point3d> pts = {{0.1, 0.2, 2.0}, {-0.5, 0.3, 3.0}};
  std::vector<cv::Point2d> expected;
  cv::Mat K(3, 3, CV_64F);
  for (int r2 = 0; r2 < 3; ++r2)
    for (int c2 = 0; c2 < 3; ++c2) K.at<double>(r2, c2) = c.K(r2, c2);
  cv::projectPoints(pts, cv::Vec3d(0.1, -0.2, 0.05), cv::Vec3d(0.2, 0, 0.5), K, c.D, expected);
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(j["pixels"][i]["u_px"].get<double>(), expected[i].x, 1e-9);
    EXPECT_NEAR(j["pixels"][i]["v_px"].get<double>(), expected[i].y, 1e-9);
  }
  // The third point ends up behind the camera after the transform? (0,0,-1) -> z = -1 + 0.5 < 0.
  EXPECT_TRUE(j["pixels"][2]["u_px"].is_null());
  EXPECT_FALSE(j["pixels"][2]["in_image"].get<bool>());
}

TEST(Mcloc, BadInputFileIsAnErrorNotACrash) {
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "/bad_cam.yaml") << "image_width: [";
  std::ofstream(dir + "/pts.json") << "[[0,0,1]]";
  const auto r = run("project --camera " + dir + "/bad_cam.yaml --points " + dir + "/pts.json --json");
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("ok").get<bool>());
  EXPECT_NE(j.at("error").get<std::string>().find("does not parse"), std::string::npos);
}
