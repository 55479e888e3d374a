// ~robot_config, the robot parameters file (config/robot.yaml) that the localizer and
// wheel_odometry require and sim_lab takes when given: one reading, one error message.
#pragma once

#include "multicam_localization/motion/robot_params.hpp"

#include <ros/node_handle.h>

#include <optional>
#include <stdexcept>
#include <string>

namespace mcl::nodelets {

/// The robot parameters from the file ~robot_config names; nullopt when it is not set (sim_lab then
/// keeps its default robot). @throws std::runtime_error naming the file when it cannot be read or is
/// invalid (motion::read_robot_params_file).
inline std::optional<motion::RobotParams> optional_robot_params_from_param(const ros::NodeHandle& pnh) {
  std::string robot_config;
  if (!pnh.getParam("robot_config", robot_config) || robot_config.empty()) return std::nullopt;
  return motion::read_robot_params_file(robot_config);
}

/// The robot parameters from the file ~robot_config names, which the localizer and wheel_odometry
/// require. @throws std::invalid_argument when ~robot_config is not set, std::runtime_error naming
/// the file when it cannot be read or is invalid.
inline motion::RobotParams robot_params_from_param(const ros::NodeHandle& pnh) {
  if (std::optional<motion::RobotParams> robot = optional_robot_params_from_param(pnh)) return *robot;
  throw std::invalid_argument("set ~robot_config to the robot parameters file (config/robot.yaml)");
}

}  // namespace mcl::nodelets
