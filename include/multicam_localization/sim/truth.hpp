// Ground truth of a simulated run as JSON (the truth.json that `mcloc sim --out` writes), so other
// modules' tests and offline tools can read what the cameras, targets and robot really were.
#pragma once

#include "multicam_localization/sim/lab.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace mcl::sim {

// Static truth: cameras (name, size, K row-major, D, T_map_camera as translation, quaternion xyzw and
// 4x4 row-major matrix), reference points, board (corners row-major), tags, obstacles, robot
// parameters and the seed.
nlohmann::json static_truth_json(const Lab& lab);
// Truth at one time: base_link pose in map (x, y, yaw and quaternion), marker position, raw wheel
// ticks, and per camera whether the marker is visible and where it projects.
nlohmann::json frame_truth_json(const Lab& lab, double t);
// Transform as {"translation": [x,y,z], "quaternion_xyzw": [...], "matrix": [16 row-major]}.
nlohmann::json transform_json(const Eigen::Isometry3d& T);

}  // namespace mcl::sim
