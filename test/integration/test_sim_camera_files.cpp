// config/sim/<camera>.yaml are the true intrinsics of the default simulated lab, loaded by the
// mjpeg_camera nodes of launch/sim_lab.launch (so the demo can skip intrinsic calibration). They
// must stay identical to what mcl::sim::Lab renders with.
#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <map>

TEST(SimCameraFiles, MatchTheDefaultLab) {
  mcl::sim::LabParams config = mcl::sim::LabParams::default_lab();
  config.render.supersampling = 1;  // the calibrations do not depend on rendering quality
  const mcl::sim::Lab lab(config, 1);
  ASSERT_EQ(lab.num_cameras(), 4);
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const auto& truth = lab.calibration(i);
    const std::string path = std::string(MCL_SOURCE_DIR) + "/config/sim/" + lab.camera_name(i) + ".yaml";
    const auto file = mcl::camera::read_camera_info_file(path);
    EXPECT_EQ(file.camera_name, truth.camera_name) << path;
    EXPECT_EQ(file.width, truth.width);
    EXPECT_EQ(file.height, truth.height);
    EXPECT_EQ(file.distortion_model, truth.distortion_model);
    EXPECT_EQ(file.D, truth.D) << path << ": regenerate with mcloc sim --out DIR --frames 1";
    EXPECT_EQ(file.K, truth.K) << path;
  }
}

TEST(SimCameraFiles, ReferencePointsMatchTheDefaultLab) {
  const mcl::sim::LabParams config = mcl::sim::LabParams::default_lab();
  const auto points =
      mcl::calib::read_reference_points_file(std::string(MCL_SOURCE_DIR) + "/config/sim/reference_points.yaml");
  ASSERT_EQ(points.ids.size(), config.reference_points.size());
  for (const auto& truth : config.reference_points) {
    EXPECT_LT((points.point(truth.id) - truth.position_m).norm(), 1e-9) << "point " << truth.id;
  }
}

// The lab's example file (config/reference_points.yaml, what lab.launch loads) is a distance matrix
// measured to the millimetre: it reconstructs the points within the rounding.
TEST(SimCameraFiles, LabDistanceMatrixExampleReconstructsThePoints) {
  const mcl::sim::LabParams config = mcl::sim::LabParams::default_lab();
  const auto points =
      mcl::calib::read_reference_points_file(std::string(MCL_SOURCE_DIR) + "/config/reference_points.yaml");
  ASSERT_TRUE(points.from_distances);
  ASSERT_EQ(points.ids.size(), config.reference_points.size());
  EXPECT_LT(points.fit_rms_m, 0.001);
  for (const auto& truth : config.reference_points) {
    EXPECT_LT((points.point(truth.id) - truth.position_m).norm(), 0.003) << "point " << truth.id;
  }
}

// Every shipped launch file parses with its required args given (roslaunch --dump-params resolves
// every $(find), $(arg), $(eval), include and rosparam file) in an environment like CI's
// (no USER variable).
TEST(LaunchFiles, AllParse) {
  const std::map<std::string, std::string> required_args{{"replay.launch", "bag:=/tmp/none.bag"},
                                                         {"sim_camera.launch", "camera:=cam1 port:=18181"},
                                                         {"lab_camera.launch", "camera:=cam1"},
                                                         {"replay_camera.launch", ""}};
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(MCL_SOURCE_DIR) + "/launch")) {
    if (entry.path().extension() != ".launch") continue;
    const std::string name = entry.path().filename().string();
    const auto it = required_args.find(name);
    const std::string cmd = "env -u USER PATH=/usr/bin:/bin roslaunch --dump-params " + entry.path().string() + " " +
                            (it == required_args.end() ? "" : it->second) + " 2>&1 >/dev/null";
    FILE* pipe = popen(cmd.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string err;
    char buf[512];
    while (fgets(buf, sizeof(buf), pipe))
      if (std::string(buf).find("File system loop") == std::string::npos) err += buf;  // rospack's noise
    const int status = pclose(pipe);
    EXPECT_EQ(WEXITSTATUS(status), 0) << name << ": " << err;
    ++checked;
  }
  EXPECT_GE(checked, 10);
}
