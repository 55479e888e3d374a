// The simulated robot's forward stereo pair as a stereo camera driver publishes it (part of sim_lab):
// <ns>/left|right/image_raw (bgr8, rectified) + camera_info with the same stamp, static tf
// base_link -> <prefix>left_optical / <prefix>right_optical (REP-103 optical frames), rendered on
// its own thread at ~stereo_rate_hz of ROS time (use_sim_time works) and only while someone
// subscribes to an image. Parameters (sim_lab's private namespace):
//   ~stereo (true), ~stereo_rate_hz (10, 0.5..30), ~stereo_ns ("stereo"),
//   ~stereo_frame_prefix ("stereo_"), ~stereo_supersampling (set in the Lab's config before).
#pragma once

#include "multicam_localization/sim/lab.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace mcl::nodelets {

class SimStereoPublisher {
 public:
  // lab must outlive this; start: the ROS time of sim time 0. Adds a "stereo" task to `updater`.
  // Throws std::invalid_argument for a rate outside 0.5..30 Hz or a lab without stereo.
  SimStereoPublisher(ros::NodeHandle nh, ros::NodeHandle pnh, const sim::Lab& lab, ros::Time start,
                     const std::string& base_frame, diagnostic_updater::Updater& updater);
  ~SimStereoPublisher();
  SimStereoPublisher(const SimStereoPublisher&) = delete;
  SimStereoPublisher& operator=(const SimStereoPublisher&) = delete;

  // base_link -> left/right optical frames, for the node's static broadcaster (one sendTransform
  // call for all static frames: a second call would replace the first on /tf_static).
  const std::vector<geometry_msgs::TransformStamped>& static_transforms() const { return statics_; }

 private:
  void loop();
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat);

  const sim::Lab& lab_;
  ros::Time start_;
  double rate_hz_ = 10.0;
  std::string left_frame_, right_frame_;
  ros::Publisher left_pub_, right_pub_, left_info_pub_, right_info_pub_;
  std::vector<geometry_msgs::TransformStamped> statics_;
  std::atomic<uint64_t> frames_{0};
  std::atomic<double> render_ms_{0.0};
  std::mutex error_mutex_;
  std::string last_error_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace mcl::nodelets
