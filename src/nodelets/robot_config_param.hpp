// ~robot_config, the robot parameters file (config/robot.yaml) that the localizer and
// wheel_odometry both require: one reading, one error message.
#pragma once

#include "multicam_localization/motion/robot_params.hpp"

#include <ros/node_handle.h>

#include <stdexcept>
#include <string>

namespace mcl::nodelets {

/// The robot parameters read from the file ~robot_config names.
/// @throws std::invalid_argument when ~robot_config is not set, std::runtime_error naming the file
/// when it cannot be read or is invalid (motion::read_robot_params_file).
inline motion::RobotParams robot_params_from_param(const ros::NodeHandle& pnh) {
  std::string robot_config;
  if (!pnh.getParam("robot_config", robot_config))
    throw std::invalid_argument("set ~robot_config to the robot parameters file (config/robot.yaml)");
  return motion::read_robot_params_file(robot_config);
}

}  // namespace mcl::nodelets
