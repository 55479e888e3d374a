// stereo_avoidance: synchronized left/right image_raw + camera_info in, disparity
// (stereo_msgs/DisparityImage; BM/SGBM + WLS, mcl::stereo) and a 3x3 escape-direction grid
// (msg/Avoidance) out, a debug image while subscribed, dynamic_reconfigure, diagnostics. In a
// nodelet manager beside the stereo driver, the images arrive without copies. See
// docs/nodes/stereo_avoidance.md.

#include "body_nodelet.hpp"
#include "multicam_localization/StereoAvoidanceConfig.h"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/rectification.hpp"
#include "stereo_conversions.hpp"
#include "stereo_params.hpp"

#include <cv_bridge/cv_bridge.h>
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
#include <sensor_msgs/image_encodings.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <pluginlib/class_list_macros.hpp>

#include <Eigen/Geometry>
#include <opencv2/core/eigen.hpp>

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>

namespace mcl::nodelets {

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

StereoAvoidance::StereoAvoidance(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), it_(nh), reconfigure_(pnh), diagnostics_(nh, pnh, pnh.getNamespace()) {
  const int queue_size = pnh_.param("queue_size", 5);
  slop_s_ = pnh_.param("approximate_sync_slop_s", 0.01);
  min_depth_m_ = pnh_.param("min_depth_m", 0.0);
  expected_rate_min_hz_ = pnh_.param("expected_rate_min_hz", 1.0);
  expected_rate_max_hz_ = pnh_.param("expected_rate_max_hz", 100.0);
  ground_frame_ = pnh_.param<std::string>("ground_frame", "");
  if (!ground_frame_.empty()) {
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh_);
  }
  if (slop_s_ <= 0) {
    ROS_WARN("~approximate_sync_slop_s must be positive, using 0.01 s");
    slop_s_ = 0.01;
  }
  disparity_pub_ = nh_.advertise<stereo_msgs::DisparityImage>("disparity", 2);
  avoidance_pub_ = nh_.advertise<multicam_localization::Avoidance>("avoidance", 5);
  debug_pub_ = it_.advertise("debug_image", 1);

  reconfigure_.setCallback([this](auto& config, uint32_t level) { on_reconfigure(config, level); });

  diagnostics_.setHardwareID("stereo_avoidance");
  rate_ = std::make_unique<diagnostic_updater::HeaderlessTopicDiagnostic>(
      "disparity", diagnostics_,
      diagnostic_updater::FrequencyStatusParam(&expected_rate_min_hz_, &expected_rate_max_hz_, 0.1, 10));
  diagnostics_.add("stereo", this, &StereoAvoidance::diagnose);

  const image_transport::TransportHints hints(pnh_.param<std::string>("image_transport", "raw"), ros::TransportHints(),
                                              pnh_);
  left_sub_.subscribe(it_, "left/image_raw", 2, hints);
  right_sub_.subscribe(it_, "right/image_raw", 2, hints);
  left_info_sub_.subscribe(nh_, "left/camera_info", 2);
  right_info_sub_.subscribe(nh_, "right/camera_info", 2);
  left_sub_.registerCallback([this](const sensor_msgs::ImageConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++left_seen_;
    last_left_stamp_ = m->header.stamp;
  });
  right_sub_.registerCallback([this](const sensor_msgs::ImageConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++right_seen_;
    last_right_stamp_ = m->header.stamp;
  });
  sync_ = std::make_unique<message_filters::Synchronizer<Policy>>(Policy(queue_size), left_sub_, left_info_sub_,
                                                                  right_sub_, right_info_sub_);
  sync_->setMaxIntervalDuration(ros::Duration(slop_s_));
  sync_->registerCallback(&StereoAvoidance::on_frames, this);
  sync_timer_ = nh_.createWallTimer(ros::WallDuration(5.0), &StereoAvoidance::check_sync, this);
  ROS_INFO("stereo_avoidance: waiting for %s and %s (+ camera_info), approximate sync slop %.3f s",
           left_sub_.getTopic().c_str(), right_sub_.getTopic().c_str(), slop_s_);
}

void StereoAvoidance::check_sync(const ros::WallTimerEvent&) {
  std::lock_guard<std::mutex> lock(mutex_);
  const bool images_flowing = left_seen_ > left_at_last_check_ && right_seen_ > 0;
  if (images_flowing && synced_ == synced_at_last_check_) {
    const double gap_s = std::abs((last_left_stamp_ - last_right_stamp_).toSec());
    ROS_WARN_THROTTLE(10.0,
                      "stereo_avoidance: left and right images arrive (%ld / %ld) but none pair up: the latest ones "
                      "are %.1f ms apart, more than ~approximate_sync_slop_s = %.1f ms (or camera_info is missing). "
                      "Synchronize the cameras or raise the slop.",
                      left_seen_, right_seen_, 1e3 * gap_s, 1e3 * slop_s_);
  }
  synced_at_last_check_ = synced_;
  left_at_last_check_ = left_seen_;
}

void StereoAvoidance::on_reconfigure(multicam_localization::StereoAvoidanceConfig& c, uint32_t) {
  const stereo::MatcherParams p = matcher_params_from_config(c);
  const stereo::AvoidanceParams a = avoidance_params_from_config(c);
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    auto matcher = std::make_unique<stereo::DisparityMatcher>(p);
    if (grid_) grid_->set_params(a);
    const std::string why = a.validate();
    if (!why.empty()) throw std::invalid_argument(why);
    matcher_ = std::move(matcher);
    matcher_params_ = p;
    avoidance_params_ = a;
  } catch (const std::exception& e) {
    last_error_ = std::string("reconfigure rejected: ") + e.what();
    ROS_ERROR("stereo_avoidance: %s (keeping the previous parameters)", last_error_.c_str());
  }
}

void StereoAvoidance::update_calibration(const sensor_msgs::CameraInfo& left, const sensor_msgs::CameraInfo& right) {
  if (rectifier_ && same_calibration(left, left_info_) && same_calibration(right, right_info_)) return;
  stereo::StereoCalibration calib{ros_glue::from_camera_info_msg(left), ros_glue::from_camera_info_msg(right)};
  stereo::Rectifier rectifier(calib);  // throws with the reason; the old one stays
  rectifier_.emplace(std::move(rectifier));
  grid_.emplace(rectifier_->geometry(), avoidance_params_);
  grid_->reset();
  left_info_ = left;
  right_info_ = right;
  const auto& g = rectifier_->geometry();
  if (min_depth_m_ > 0) {
    auto p = matcher_params_;
    p.num_disparities = stereo::num_disparities_for_depth(g, min_depth_m_, p.min_disparity);
    matcher_ = std::make_unique<stereo::DisparityMatcher>(p);
    matcher_params_ = p;
  }
  ROS_INFO("stereo_avoidance: calibration %dx%d, f %.1f px, baseline %.4f m, %s; disparities %d..%d", g.width, g.height,
           g.fx, g.baseline_m, rectifier_->is_identity() ? "already rectified" : "rectifying",
           matcher_params_.min_disparity, matcher_params_.min_disparity + matcher_params_.num_disparities - 1);
}

// The floor (z = 0 of ~ground_frame) in the left rectified frame: T_ground_rect = T_ground_camera * R^T
// (camera_info's R maps camera to rectified coordinates). Until tf has it, every near pixel counts.
void StereoAvoidance::update_ground_plane(const std::string& camera_frame) {
  if (ground_frame_.empty() || !grid_ || grid_->ground_plane()) return;
  try {
    const Eigen::Isometry3d T_g_camera =
        tf2::transformToEigen(tf_buffer_->lookupTransform(ground_frame_, camera_frame, ros::Time(0)));
    cv::Matx33d R_g_camera;
    cv::eigen2cv(Eigen::Matrix3d(T_g_camera.linear()), R_g_camera);
    const Eigen::Vector3d t = T_g_camera.translation();
    grid_->set_ground_plane(stereo::ground_plane_from_camera_pose(R_g_camera, cv::Vec3d(t.x(), t.y(), t.z()),
                                                                  cv::Matx33d(left_info_.R.data())));
    ROS_INFO("stereo_avoidance: floor removal on: %s is %.3f m above the floor of %s", camera_frame.c_str(), t.z(),
             ground_frame_.c_str());
  } catch (const std::exception& e) {
    ROS_WARN_THROTTLE(5.0, "stereo_avoidance: no floor removal yet (tf %s <- %s: %s)", ground_frame_.c_str(),
                      camera_frame.c_str(), e.what());
  }
}

void StereoAvoidance::on_frames(const sensor_msgs::ImageConstPtr& left,
                                const sensor_msgs::CameraInfoConstPtr& left_info,
                                const sensor_msgs::ImageConstPtr& right,
                                const sensor_msgs::CameraInfoConstPtr& right_info) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++synced_;
  try {
    update_calibration(*left_info, *right_info);
    update_ground_plane(left->header.frame_id);
    const auto t0 = std::chrono::steady_clock::now();
    const auto l = cv_bridge::toCvShare(left);
    const auto r = cv_bridge::toCvShare(right);
    cv::Mat lm = l->image, rm = r->image;
    // RGB input: the grey conversion weights differ from BGR's only slightly; swap for correctness.
    if (left->encoding == sensor_msgs::image_encodings::RGB8) cv::cvtColor(lm, lm, cv::COLOR_RGB2BGR);
    if (right->encoding == sensor_msgs::image_encodings::RGB8) cv::cvtColor(rm, rm, cv::COLOR_RGB2BGR);
    rectifier_->rectify(lm, rm, left_rect_, right_rect_);
    last_rectify_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const auto& result = matcher_->compute(left_rect_, right_rect_);
    last_times_ = result.times;
    const auto avoid = grid_->update(result.disparity, result.valid_roi);
    std_msgs::Header header = left->header;
    disparity_pub_.publish(to_disparity_image_msg(header, result, rectifier_->geometry(), matcher_params_));
    avoidance_pub_.publish(to_avoidance_msg(header, avoid));
    if (debug_pub_.getNumSubscribers() > 0) {
      const float max_d = static_cast<float>(matcher_params_.min_disparity + matcher_params_.num_disparities);
      debug_pub_.publish(cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8,
                                            stereo::draw_avoidance(result.disparity, avoid, max_d))
                             .toImageMsg());
    }
    rate_->tick();
    ++processed_;
  } catch (const std::exception& e) {
    ++dropped_;
    last_error_ = e.what();
    ROS_WARN_THROTTLE(5.0, "stereo_avoidance: dropped a frame: %s", e.what());
  }
}

void StereoAvoidance::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!rectifier_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no synchronized stereo frame yet");
  } else if (!last_error_.empty() && dropped_ > 0) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "frames dropped: " + last_error_);
  } else {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  }
  status.add("frames processed", processed_);
  status.add("frames dropped", dropped_);
  status.add("left images", left_seen_);
  status.add("right images", right_seen_);
  status.add("synchronized sets", synced_);
  status.add("last error", last_error_);
  status.add("method", stereo::describe(matcher_params_));
  status.add("rectify ms", last_rectify_ms_);
  status.add("match left ms", last_times_.left_ms);
  status.add("match right ms", last_times_.right_ms);
  status.add("wls ms", last_times_.wls_ms);
  status.add("disparity total ms", last_times_.total_ms);
  status.add("floor removal", ground_frame_.empty()            ? std::string("off")
                              : grid_ && grid_->ground_plane() ? "on (" + ground_frame_ + ")"
                                                               : "waiting for tf " + ground_frame_);
}

class StereoAvoidanceNodelet : public BodyNodelet<StereoAvoidance> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::StereoAvoidanceNodelet, nodelet::Nodelet)
