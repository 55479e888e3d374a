// The stereo_avoidance node's ROS side (shared by the node and the nodelet): synchronized
// left/right image_raw + camera_info in, disparity (stereo_msgs/DisparityImage) and avoidance
// (msg/Avoidance) out, a debug image while subscribed, dynamic_reconfigure, diagnostics.
#pragma once

#include "multicam_localization/StereoAvoidanceConfig.h"
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/publisher.h>
#include <diagnostic_updater/update_functions.h>
#include <dynamic_reconfigure/server.h>
#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <memory>
#include <mutex>
#include <optional>

namespace mcl::ros_glue {

class StereoAvoidance {
 public:
  // nh: topics (left/image_raw, left/camera_info, right/..., disparity, avoidance, debug_image);
  // pnh: parameters (~approximate_sync_slop_s, ~queue_size, ~min_depth_m, ~ground_frame, + the
  // .cfg ones). ~ground_frame (e.g. base_link, "" = off): a frame whose z = 0 plane is the floor;
  // the floor it implies (tf ground_frame <- the left image's frame) is not an obstacle.
  StereoAvoidance(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  using Policy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::CameraInfo,
                                                                 sensor_msgs::Image, sensor_msgs::CameraInfo>;
  void on_frames(const sensor_msgs::ImageConstPtr& left, const sensor_msgs::CameraInfoConstPtr& left_info,
                 const sensor_msgs::ImageConstPtr& right, const sensor_msgs::CameraInfoConstPtr& right_info);
  void on_reconfigure(multicam_localization::StereoAvoidanceConfig& config, uint32_t level);
  void check_sync(const ros::WallTimerEvent&);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void update_calibration(const sensor_msgs::CameraInfo& left, const sensor_msgs::CameraInfo& right);
  void update_ground_plane(const std::string& camera_frame);

  ros::NodeHandle nh_, pnh_;
  image_transport::ImageTransport it_;
  image_transport::SubscriberFilter left_sub_, right_sub_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> left_info_sub_, right_info_sub_;
  std::unique_ptr<message_filters::Synchronizer<Policy>> sync_;
  ros::Publisher disparity_pub_, avoidance_pub_;
  image_transport::Publisher debug_pub_;
  dynamic_reconfigure::Server<multicam_localization::StereoAvoidanceConfig> reconfigure_;
  diagnostic_updater::Updater diagnostics_;
  double expected_rate_min_hz_ = 1, expected_rate_max_hz_ = 100;
  std::unique_ptr<diagnostic_updater::HeaderlessTopicDiagnostic> rate_;
  ros::WallTimer sync_timer_;

  std::mutex mutex_;  // guards everything below (reconfigure and frames may run on different threads)
  stereo::MatcherParams matcher_params_;
  stereo::AvoidanceParams avoidance_params_;
  std::unique_ptr<stereo::DisparityMatcher> matcher_;
  std::optional<stereo::Rectifier> rectifier_;
  std::optional<stereo::AvoidanceGrid> grid_;
  sensor_msgs::CameraInfo left_info_, right_info_;
  double min_depth_m_ = 0;
  std::string ground_frame_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  double slop_s_ = 0.01;
  cv::Mat left_rect_, right_rect_;
  // Synchronization watch: images seen per side, synchronized sets, the latest stamps.
  long left_seen_ = 0, right_seen_ = 0, synced_ = 0, synced_at_last_check_ = 0, left_at_last_check_ = 0;
  ros::Time last_left_stamp_, last_right_stamp_;
  long processed_ = 0, dropped_ = 0;
  std::string last_error_;
  stereo::StageTimes last_times_;
  double last_rectify_ms_ = 0;
};

}  // namespace mcl::ros_glue
