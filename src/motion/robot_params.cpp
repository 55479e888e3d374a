#include "multicam_localization/motion/robot_params.hpp"

#include "problems.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

namespace mcl::motion {

double RobotParams::metres_per_tick() const { return 2.0 * M_PI * wheel_radius_m / ticks_per_rev; }

std::string RobotParams::validate() const {
  std::vector<std::string> problems;
  if (ticks_per_rev <= 0)
    problems.push_back("ticks_per_rev must be positive (22016 for 512 pulses x 43:1), got " +
                       std::to_string(ticks_per_rev));
  if (!(wheel_radius_m > 0.0) || !std::isfinite(wheel_radius_m))
    problems.push_back("wheel_radius_m must be a positive number of metres, got " + std::to_string(wheel_radius_m));
  if (!(axle_length_m > 0.0) || !std::isfinite(axle_length_m))
    problems.push_back("axle_length_m must be a positive number of metres, got " + std::to_string(axle_length_m));
  if (!marker_offset_m.allFinite()) problems.push_back("marker offset must be finite");
  if (!(marker_radius_m >= 0.0 && marker_radius_m < 1.0))
    problems.push_back("marker_radius_m must be in [0, 1) m, got " + std::to_string(marker_radius_m));
  if (!(noise.slip_variance_m2_per_m >= 0.0) || !std::isfinite(noise.slip_variance_m2_per_m))
    problems.push_back("slip_variance_m2_per_m must be >= 0, got " + std::to_string(noise.slip_variance_m2_per_m));
  const auto non_negative = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!non_negative(noise.scale_std) || noise.scale_std > 0.5)
    problems.push_back("wheel_scale_std must be in [0, 0.5], got " + std::to_string(noise.scale_std));
  if (!non_negative(noise.scale_random_walk_per_sqrt_m) || noise.scale_random_walk_per_sqrt_m > 0.5)
    problems.push_back("wheel_scale_random_walk_per_sqrt_m must be in [0, 0.5], got " +
                       std::to_string(noise.scale_random_walk_per_sqrt_m));
  if (!non_negative(noise.random_slip_variance()))
    problems.push_back("random_slip_variance_m2_per_m must be >= 0, got " +
                       std::to_string(noise.random_slip_variance()));
  return join_problems(problems);
}

RobotParams read_robot_params_file(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot read robot parameters '" + path + "': " + e.what());
  }
  if (!root.IsMap()) throw std::runtime_error("robot parameters '" + path + "' must be a YAML map");
  RobotParams p;
  auto need = [&](const char* key) {
    if (!root[key]) throw std::runtime_error("robot parameters '" + path + "' lack the key '" + key + "'");
    return root[key];
  };
  try {
    p.ticks_per_rev = need("ticks_per_rev").as<int>();
    p.wheel_radius_m = need("wheel_radius_m").as<double>();
    p.axle_length_m = need("axle_length_m").as<double>();
    p.invert_left = root["invert_left"] ? root["invert_left"].as<bool>() : false;
    p.invert_right = root["invert_right"] ? root["invert_right"].as<bool>() : false;
    // Required: without it every fix would be taken as the height of base_link.
    p.marker_offset_m.z() = need("marker_height_m").as<double>();
    if (root["marker_offset_x_m"]) p.marker_offset_m.x() = root["marker_offset_x_m"].as<double>();
    if (root["marker_offset_y_m"]) p.marker_offset_m.y() = root["marker_offset_y_m"].as<double>();
    if (root["marker_radius_m"]) p.marker_radius_m = root["marker_radius_m"].as<double>();
    if (root["slip_variance_m2_per_m"]) p.noise.slip_variance_m2_per_m = root["slip_variance_m2_per_m"].as<double>();
    if (root["wheel_scale_std"]) p.noise.scale_std = root["wheel_scale_std"].as<double>();
    if (root["wheel_scale_random_walk_per_sqrt_m"])
      p.noise.scale_random_walk_per_sqrt_m = root["wheel_scale_random_walk_per_sqrt_m"].as<double>();
    if (root["random_slip_variance_m2_per_m"])
      p.noise.random_slip_variance_m2_per_m = root["random_slip_variance_m2_per_m"].as<double>();
  } catch (const YAML::Exception& e) {
    throw std::runtime_error("robot parameters '" + path + "': bad value: " + e.what());
  }
  if (const std::string problem = p.validate(); !problem.empty())
    throw std::runtime_error("robot parameters '" + path + "': " + problem);
  return p;
}

}  // namespace mcl::motion
