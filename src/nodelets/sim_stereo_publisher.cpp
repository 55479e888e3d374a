#include "sim_stereo_publisher.hpp"

#include "multicam_localization/ros/conversions.hpp"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <Eigen/Geometry>

#include <chrono>
#include <stdexcept>

namespace mcl::nodelets {

SimStereoPublisher::SimStereoPublisher(ros::NodeHandle nh, ros::NodeHandle pnh, const sim::Lab& lab, ros::Time start,
                                       const std::string& base_frame, diagnostic_updater::Updater& updater)
    : lab_(lab), start_(start) {
  if (!lab.config().stereo.enabled)
    throw std::invalid_argument("sim stereo: the lab has no stereo pair (config.stereo.enabled)");
  rate_hz_ = pnh.param("stereo_rate_hz", 10.0);
  if (!(rate_hz_ >= 0.5 && rate_hz_ <= 30.0)) {
    throw std::invalid_argument("~stereo_rate_hz must be in [0.5, 30], got " + std::to_string(rate_hz_));
  }
  const std::string ns = pnh.param<std::string>("stereo_ns", "stereo");
  const std::string prefix = pnh.param<std::string>("stereo_frame_prefix", "stereo_");
  left_frame_ = prefix + "left_optical";
  right_frame_ = prefix + "right_optical";
  ros::NodeHandle snh(nh, ns);
  left_pub_ = snh.advertise<sensor_msgs::Image>("left/image_raw", 1);
  right_pub_ = snh.advertise<sensor_msgs::Image>("right/image_raw", 1);
  left_info_pub_ = snh.advertise<sensor_msgs::CameraInfo>("left/camera_info", 1);
  right_info_pub_ = snh.advertise<sensor_msgs::CameraInfo>("right/camera_info", 1);

  // The mount is fixed on the robot: take it from a frame at t = 0 (geometry only, no depth).
  const auto& st = lab.config().stereo;
  const sim::StereoFrame f0 = lab.render_stereo(0.0, false);
  Eigen::Isometry3d T_left_right = Eigen::Isometry3d::Identity();
  T_left_right.translation().x() = st.baseline_m;
  statics_ = {
      ros_glue::to_transform_stamped_msg(f0.T_base_left_optical, ros::Time(), base_frame, left_frame_),
      ros_glue::to_transform_stamped_msg(f0.T_base_left_optical * T_left_right, ros::Time(), base_frame, right_frame_)};
  for (auto& tf : statics_) tf.header.stamp = start;
  updater.add("stereo", this, &SimStereoPublisher::diagnose);
  ROS_INFO(
      "sim_lab: stereo pair %dx%d, baseline %.3f m, %.1f Hz on %s/{left,right}/image_raw (rendered while subscribed)",
      st.width, st.height, st.baseline_m, rate_hz_, snh.getNamespace().c_str());
  thread_ = std::thread([this] { loop(); });
}

SimStereoPublisher::~SimStereoPublisher() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void SimStereoPublisher::loop() {
  ros::Rate rate(rate_hz_);
  while (running_ && ros::ok()) {
    const bool wanted = left_pub_.getNumSubscribers() > 0 || right_pub_.getNumSubscribers() > 0;
    const ros::Time stamp = ros::Time::now();
    if (wanted && !stamp.isZero()) {
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const sim::StereoFrame f = lab_.render_stereo(std::max(0.0, (stamp - start_).toSec()), false);
        std_msgs::Header header;
        header.stamp = stamp;
        header.frame_id = left_frame_;
        auto left_info = ros_glue::to_camera_info_msg(f.left);
        left_info.header = header;
        left_pub_.publish(cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, f.left_bgr).toImageMsg());
        left_info_pub_.publish(left_info);
        header.frame_id = right_frame_;
        auto right_info = ros_glue::to_camera_info_msg(f.right);
        right_info.header = header;
        right_pub_.publish(cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, f.right_bgr).toImageMsg());
        right_info_pub_.publish(right_info);
        ++frames_;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mutex_);
        last_error_ = e.what();
      }
      render_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    rate.sleep();
  }
}

void SimStereoPublisher::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  std::lock_guard<std::mutex> lock(error_mutex_);
  const double ms = render_ms_;
  if (!last_error_.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "last error: " + last_error_);
  } else if (ms > 1000.0 / rate_hz_) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "stereo rendering is slower than ~stereo_rate_hz");
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, frames_ > 0 ? "publishing" : "no subscriber: not rendering");
  }
  stat.add("stereo pairs published", frames_.load());
  stat.add("render ms (both views)", ms);
  stat.add("rate Hz", rate_hz_);
}

}  // namespace mcl::nodelets
