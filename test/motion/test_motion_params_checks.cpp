// The motion core refuses the settings a careless user writes: a robot file without
// marker_height_m, and a NaN mahalanobis_threshold.
#include "multicam_localization/motion/fusion_filter.hpp"
#include "multicam_localization/motion/robot_params.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <limits>

using namespace mcl::motion;

TEST(MotionParamsChecks, ARobotFileWithoutMarkerHeightIsRefusedByName) {
  const std::string path = std::string(::testing::TempDir()) + "/mcl_robot_" + std::to_string(::getpid()) + ".yaml";
  std::ofstream(path) << "ticks_per_rev: 22016\nwheel_radius_m: 0.1\naxle_length_m: 0.5\n";
  try {
    read_robot_params_file(path);
    ADD_FAILURE() << "accepted a robot file without marker_height_m";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("marker_height_m"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "ticks_per_rev: 22016\nwheel_radius_m: 0.1\naxle_length_m: 0.5\nmarker_height_m: 1.2\n";
  EXPECT_DOUBLE_EQ(read_robot_params_file(path).marker_offset_m.z(), 1.2);
  std::remove(path.c_str());
}

TEST(MotionParamsChecks, ANanGateIsRefused) {
  FusionParams config;
  config.mahalanobis_threshold = std::numeric_limits<double>::quiet_NaN();
  try {
    FusionFilter filter(config);
    ADD_FAILURE() << "accepted a NaN mahalanobis_threshold";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mahalanobis_threshold"), std::string::npos) << e.what();
  }
  config.mahalanobis_threshold = 0;  // no gate: allowed
  EXPECT_NO_THROW(FusionFilter{config});
}

// validate() (docs/conventions.md): "" for the defaults; every problem at once, each naming its
// field, without throwing; the constructors that take the struct refuse it with that text.
TEST(MotionParamsChecks, ValidateNamesEveryProblemAndNeverThrows) {
  EXPECT_EQ(RobotParams{}.validate(), "");
  EXPECT_EQ(TimeOffsetParams{}.validate(), "");
  EXPECT_EQ(PixelNoiseParams{}.validate(), "");
  RobotParams robot;
  robot.wheel_radius_m = -0.01;
  robot.axle_length_m = std::numeric_limits<double>::quiet_NaN();
  std::string problem;
  EXPECT_NO_THROW(problem = robot.validate());
  EXPECT_NE(problem.find("wheel_radius_m"), std::string::npos) << problem;
  EXPECT_NE(problem.find("axle_length_m"), std::string::npos) << problem;
  EXPECT_NE(problem.find("; "), std::string::npos) << problem;
  FusionParams config;
  config.robot = robot;
  try {
    FusionFilter filter(config);
    ADD_FAILURE() << "a filter with a negative wheel radius was built";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), problem);
  }
  TimeOffsetParams timing;
  timing.initial_std_s = 0.0;
  timing.jitter_forgetting = 2.0;
  problem = timing.validate();
  EXPECT_NE(problem.find("initial_std_s"), std::string::npos) << problem;
  EXPECT_NE(problem.find("jitter_forgetting"), std::string::npos) << problem;
}
