// The sim_lab node's ROS side that is not the node itself: its private parameters as an options
// struct, and the ground truth (camera poses, robot pose) as messages.
#pragma once

#include "multicam_localization/SimFrameTruth.h"
#include "multicam_localization/sim/lab.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/node_handle.h>

#include <cstdint>
#include <string>
#include <vector>

namespace mcl::nodelets {

struct SimLabOptions {
  sim::LabParams lab = sim::LabParams::default_lab();       // + ~jpeg_quality, ~noise_sigma, ~exposure_s,
                                                            // ~wheel_slip_sigma, ~tick_noise, ~undistorted,
                                                            // ~stereo, ~stereo_supersampling, ~timing, ~fps,
                                                            // ~speed_mps, ~blind_all_but, ~blind_from_s,
                                                            // ~blind_until_s
  uint64_t seed = 1;                                        // ~seed
  double fps = 10.0;                                        // ~fps, 1..30
  std::string map_frame = "map", base_frame = "base_link";  // ~map_frame, ~base_frame
  double cmd_vel_timeout_s = 0.5;                           // ~cmd_vel_timeout_s
  double tick_rate_hz = 50.0;                               // ~tick_rate_hz, (0, 1000]
  int base_port = 0;                                        // ~base_port (0 = any free port)
  std::string camera_info_dir;                              // ~camera_info_dir ("" = none written)
  std::string truth_prefix = "truth/";                      // ~truth_prefix
  int drop_camera = -1;                                     // index of ~drop_camera ("" = -1: none)
  double drop_after_s = 0.0;                                // ~drop_after_s
};
// Throws std::invalid_argument saying which parameter is wrong.
SimLabOptions sim_lab_options_from_params(const ros::NodeHandle& pnh);

// map_frame -> <prefix><camera>_optical for every camera of the lab (stamp left zero).
std::vector<geometry_msgs::TransformStamped> truth_camera_transforms(const sim::Lab& lab, const std::string& map_frame,
                                                                     const std::string& prefix);

// The resolved camera timing as parameters: ~timing_resolved and ~<camera>/timing/{period_s, phase_s,
// rate_drift, sends_timestamp, stamp_offset_s, stamp_drift, latency_mean_s, latency_jitter_s,
// drop_probability} (the truth a time-offset estimate is checked against).
void set_timing_params(ros::NodeHandle& pnh, const sim::Lab& lab);

// A frame event as the frame_truth message; times are `start` + sim time, `published` the ROS time
// it went to the server (ignored for a dropped frame).
multicam_localization::SimFrameTruth to_frame_truth_msg(const sim::FrameEvent& e, const ros::Time& start,
                                                        const std::string& camera, const ros::Time& published);

// The child frame's pose in the parent frame, with the transform's header.
geometry_msgs::PoseStamped to_pose_stamped_msg(const geometry_msgs::TransformStamped& tf);

}  // namespace mcl::nodelets
