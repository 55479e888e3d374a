// Our camera_info YAML against camera_calibration_parsers, the loader camera_info_manager uses.
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <camera_calibration_parsers/parse.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>

namespace {

mcl::camera::CameraCalibration sample_calibration(std::mt19937& rng, bool rational) {
  std::uniform_real_distribution<double> u(-1, 1);
  mcl::camera::CameraCalibration c;
  c.camera_name = "cam3";
  c.width = 1280;
  c.height = 720;
  c.K << 1255.123456789 + u(rng), 0, 640.25 + u(rng), 0, 1254.987654321 + u(rng), 360.75 + u(rng), 0, 0, 1;
  c.distortion_model = rational ? "rational_polynomial" : "plumb_bob";
  c.D.clear();
  for (int i = 0; i < (rational ? 8 : 5); ++i) c.D.push_back(0.1 * u(rng));
  c.R = Eigen::Matrix3d::Identity();
  c.set_monocular_projection();
  return c;
}

std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/mcl_" + name + "_" + std::to_string(::getpid()) + ".yaml";
}

}  // namespace

TEST(CameraInfoYaml, WeWriteTheyRead) {
  std::mt19937 rng(7);
  for (bool rational : {false, true}) {
    const auto ours = sample_calibration(rng, rational);
    const std::string path = temp_path("ours");
    mcl::camera::write_camera_info_file(path, ours);
    std::string name;
    sensor_msgs::CameraInfo theirs;
    ASSERT_TRUE(camera_calibration_parsers::readCalibration(path, name, theirs));
    EXPECT_EQ(name, ours.camera_name);
    const auto expected = mcl::ros_glue::to_camera_info_msg(ours);
    EXPECT_EQ(theirs.width, expected.width);
    EXPECT_EQ(theirs.height, expected.height);
    EXPECT_EQ(theirs.distortion_model, expected.distortion_model);
    ASSERT_EQ(theirs.D.size(), expected.D.size());
    // 17 significant digits: the doubles survive the text round trip bit for bit.
    for (size_t i = 0; i < theirs.D.size(); ++i) EXPECT_EQ(theirs.D[i], expected.D[i]);
    for (int i = 0; i < 9; ++i) EXPECT_EQ(theirs.K[i], expected.K[i]);
    for (int i = 0; i < 9; ++i) EXPECT_EQ(theirs.R[i], expected.R[i]);
    for (int i = 0; i < 12; ++i) EXPECT_EQ(theirs.P[i], expected.P[i]);
    std::remove(path.c_str());
  }
}

TEST(CameraInfoYaml, TheyWriteWeRead) {
  std::mt19937 rng(8);
  for (bool rational : {false, true}) {
    const auto source = sample_calibration(rng, rational);
    const auto msg = mcl::ros_glue::to_camera_info_msg(source);
    const std::string path = temp_path("theirs");
    ASSERT_TRUE(camera_calibration_parsers::writeCalibration(path, "cam_theirs", msg));
    const auto ours = mcl::camera::read_camera_info_file(path);
    EXPECT_EQ(ours.camera_name, "cam_theirs");
    EXPECT_EQ(ours.width, source.width);
    EXPECT_EQ(ours.height, source.height);
    EXPECT_EQ(ours.distortion_model, source.distortion_model);
    ASSERT_EQ(ours.D.size(), source.D.size());
    // camera_calibration_parsers writes fixed precision; compare at what it keeps.
    for (size_t i = 0; i < ours.D.size(); ++i) EXPECT_NEAR(ours.D[i], source.D[i], 1e-5);
    EXPECT_LT((ours.K - source.K).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((ours.P - source.P).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((ours.R - source.R).cwiseAbs().maxCoeff(), 1e-9);
    std::remove(path.c_str());
  }
}

TEST(CameraInfoYaml, MalformedFilesGiveClearErrors) {
  auto expect_error = [](const std::string& text, const std::string& fragment) {
    try {
      mcl::camera::parse_camera_info_yaml(text);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("image_width: 10\nimage_height: 10\n", "camera_matrix");
  expect_error("image_width: [\n", "does not parse");
  expect_error("image_width: 10\nimage_height: 10\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0]}\n",
               "8 values");
  expect_error(
      "image_width: 10\nimage_height: 10\ncamera_matrix: {rows: 3, cols: 3, data: [-5, 0, 0, 0, 1, 0, 0, 0, 1]}\n",
      "fx, fy > 0");
  EXPECT_THROW(mcl::camera::read_camera_info_file("/nonexistent/cam.yaml"), std::runtime_error);
}
