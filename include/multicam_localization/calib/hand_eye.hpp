// Hand-eye calibration of a camera on the robot (seed 003 question 2): solves AX = XB for the
// camera's pose in the gripper/base_link frame with cv::calibrateHandEye (Tsai-Lenz and others).
#pragma once

#include "multicam_localization/geometry/rigid_transform.hpp"

#include <string>
#include <vector>

namespace mcl::calib {

enum class HandEyeMethod { kTsai, kPark, kHoraud, kAndreff, kDaniilidis };
// "tsai", "park", "horaud", "andreff", "daniilidis". Throws std::invalid_argument otherwise.
HandEyeMethod hand_eye_method_from_name(const std::string& name);

struct HandEyeResult {
  geometry::Transform T_gripper_camera = geometry::Transform::Identity();
  // Consistency over all station pairs of A X = X B (A: gripper motion, B: camera motion).
  double rms_rotation_rad = 0.0;
  double rms_translation_m = 0.0;
};

// T_base_gripper[i]: gripper pose from the robot (odometry / controller); T_camera_target[i]: the
// target's pose in the camera at the same station (e.g. from solve_pnp). Needs >= 3 stations with
// motions about non-parallel axes. Throws std::invalid_argument otherwise.
HandEyeResult calibrate_hand_eye(const std::vector<geometry::Transform>& T_base_gripper,
                                 const std::vector<geometry::Transform>& T_camera_target,
                                 HandEyeMethod method = HandEyeMethod::kTsai);

}  // namespace mcl::calib
