// wheel_odometry: raw encoder counters (wheel_ticks, msg/WheelTicks) -> odom (nav_msgs/Odometry in
// odom, child base_link, with covariance) and tf odom -> base_link. Robot parameters come from
// ~robot_config (config/robot.yaml); the odometry itself is motion::DiffDriveOdometry.
#include "body_nodelet.hpp"
#include "multicam_localization/WheelTicks.h"
#include "multicam_localization/motion/diff_drive_odometry.hpp"
#include "multicam_localization/ros/motion_conversions.hpp"
#include "multicam_localization/ros/param_checks.hpp"
#include "robot_config_param.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/update_functions.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2_ros/transform_broadcaster.h>

#include <pluginlib/class_list_macros.hpp>

namespace mcl::nodelets {

class WheelOdometry {
 public:
  WheelOdometry(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : odometry_(robot_params_from_param(pnh), ros_glue::checked_int_param(pnh, "velocity_window", 5, 1, 1000),
                  ros_glue::checked_double_param(pnh, "max_wheel_speed_mps", 5.0, 0.01, 100.0)),
        updater_(nh, pnh, pnh.getNamespace()),
        rate_(diagnostic_updater::FrequencyStatusParam(&min_hz_, &max_hz_, 0.1, 10)) {
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    pnh.param("publish_tf", publish_tf_, true);
    min_hz_ = ros_glue::checked_double_param(pnh, "expected_rate_hz", 50.0, 0.1, 10000.0,
                                             "the wheel_ticks rate diagnostics expect");
    min_hz_ *= 0.5;
    max_hz_ = min_hz_ * 4.0;
    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 50);
    ticks_sub_ = nh.subscribe("wheel_ticks", 100, &WheelOdometry::on_ticks, this);
    updater_.setHardwareID("wheel_encoders");
    updater_.add("odometry", this, &WheelOdometry::diagnose);
    updater_.add(rate_);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  }

 private:
  void on_ticks(const multicam_localization::WheelTicks& msg) {
    using Status = motion::DiffDriveOdometry::Status;
    const ros::Time stamp = msg.header.stamp.isZero() ? ros::Time::now() : msg.header.stamp;
    rate_.tick();
    const Status status = odometry_.update(stamp.toSec(), msg.left, msg.right);
    if (status == Status::kTimeWentBackwards) {
      ++backwards_;
      ROS_WARN("wheel_odometry: tick stamp went back in time (rosbag loop or clock reset): counters re-baselined");
      return;
    }
    if (status == Status::kImplausibleJump) {
      ++glitches_;
      ROS_WARN_THROTTLE(5.0,
                        "wheel_odometry: counter jump faster than max_wheel_speed_mps (encoder reset?): step dropped");
      return;
    }
    const auto& pose = odometry_.pose();
    odom_pub_.publish(ros_glue::to_odometry_msg(stamp, odom_frame_, base_frame_, pose, odometry_.covariance(),
                                                odometry_.linear_velocity_mps(), odometry_.angular_velocity_radps(),
                                                odometry_.linear_velocity_variance(),
                                                odometry_.angular_velocity_variance()));
    if (publish_tf_) tf_.sendTransform(ros_glue::to_transform_stamped_msg(pose, stamp, odom_frame_, base_frame_));
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    if (!odometry_.last_stamp_s())
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no wheel_ticks received yet");
    else if (glitches_ > 0 || backwards_ > 0)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "counter glitches or backwards stamps seen");
    else
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
    stat.add("distance_m", odometry_.total_distance_m());
    stat.add("x_std_m", std::sqrt(odometry_.covariance()(0, 0)));
    stat.add("y_std_m", std::sqrt(odometry_.covariance()(1, 1)));
    stat.add("yaw_std_rad", std::sqrt(odometry_.covariance()(2, 2)));
    stat.add("glitches_dropped", glitches_);
    stat.add("backwards_stamps", backwards_);
  }

  motion::DiffDriveOdometry odometry_;
  std::string odom_frame_, base_frame_;
  bool publish_tf_ = true;
  double min_hz_ = 25.0, max_hz_ = 100.0;
  ros::Publisher odom_pub_;
  ros::Subscriber ticks_sub_;
  tf2_ros::TransformBroadcaster tf_;
  diagnostic_updater::Updater updater_;
  diagnostic_updater::FrequencyStatus rate_;
  ros::Timer diag_timer_;
  uint64_t glitches_ = 0, backwards_ = 0;
};

class WheelOdometryNodelet : public BodyNodelet<WheelOdometry> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::WheelOdometryNodelet, nodelet::Nodelet)
