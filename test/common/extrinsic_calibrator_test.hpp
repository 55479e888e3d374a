// Shared start of the extrinsic_calibrator rostests (header only: test/common has no test
// executable of its own): the test's ROS node, and the calibrator's saved file cleared.
#pragma once

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <filesystem>
#include <string>

// ros::init for the test process (before the node handle exists).
struct RosInit {
  explicit RosInit(const std::string& name) {
    int argc = 0;
    ros::init(argc, nullptr, name);
  }
};

// The test's ROS node: callbacks spin on 2 threads for the node's lifetime.
struct RosTestNode : private RosInit {
  explicit RosTestNode(const std::string& name) : RosInit(name) { spinner.start(); }
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner{2};
};

// The calibrator's ~extrinsics_file into `file`, removed with its .bak so the test starts without a
// saved calibration. Call through ASSERT_NO_FATAL_FAILURE: fails when the parameter is not set.
inline void remove_saved_extrinsics(std::string& file) {
  ASSERT_TRUE(ros::param::get("/extrinsic_calibrator/extrinsics_file", file));
  std::filesystem::remove(file);
  std::filesystem::remove(file + ".bak");
}
