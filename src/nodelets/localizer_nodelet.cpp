// localizer: fuses wheel odometry (odom, nav_msgs/Odometry) with camera position fixes (pose,
// geometry_msgs/PoseWithCovarianceStamped in map from the triangulator) in motion::FusionFilter.
// Publishes tf map -> odom (REP-105: the tree stays map -> odom -> base_link), ~pose and
// ~odometry (map -> base_link), diagnostics; ~set_pose (srv/SetPose) and initialpose reinitialize.
// With ~cameras, each camera's marker observations (<camera>/blobs, camera_info, tf) are used at
// their own stamps as projection updates (free-running cameras; see LocalizerCameras), and the
// triangulator's fixes only when ~use_fixes is true.
#include "body_nodelet.hpp"
#include "localizer_cameras.hpp"
#include "multicam_localization/SetPose.h"
#include "multicam_localization/motion/fusion_filter.hpp"
#include "multicam_localization/ros/motion_conversions.hpp"
#include "robot_config_param.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2_ros/transform_broadcaster.h>

#include <pluginlib/class_list_macros.hpp>

#include <deque>
#include <memory>

namespace mcl::nodelets {

using motion::FusionFilter;

// ~robot_config (robot.yaml) and the filter's parameters; throws saying what is wrong.
motion::FusionParams fusion_params_from_params(const ros::NodeHandle& pnh) {
  motion::FusionParams params;
  params.robot = robot_params_from_param(pnh);
  ros_glue::read_fusion_params(pnh, params);
  return params;
}

class Localizer {
 public:
  Localizer(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : filter_(fusion_params_from_params(pnh)),
        cameras_(nh, read_localizer_camera_options(pnh), filter_, nullptr),
        updater_(nh, pnh, pnh.getNamespace()) {
    pnh.param<std::string>("map_frame", map_frame_, "map");
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    pnh.param("publish_tf", publish_tf_, true);
    pnh.param("use_fix_yaw", use_fix_yaw_, true);
    pose_pub_ = pnh.advertise<geometry_msgs::PoseWithCovarianceStamped>("pose", 10);
    odom_pub_ = pnh.advertise<nav_msgs::Odometry>("odometry", 10);
    odom_sub_ = nh.subscribe("odom", 100, &Localizer::on_odom, this);
    pnh.param("use_fixes", use_fixes_, !cameras_.enabled());
    if (use_fixes_) fix_sub_ = nh.subscribe("pose", 50, &Localizer::on_fix, this);
    initialpose_sub_ = nh.subscribe("initialpose", 1, &Localizer::on_initialpose, this);
    set_pose_srv_ = pnh.advertiseService("set_pose", &Localizer::on_set_pose, this);
    updater_.setHardwareID("localizer");
    updater_.add("fusion", this, &Localizer::diagnose);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  }

 private:
  void check_clock() {
    const uint64_t resets = filter_.stats().resets;
    filter_.check_clock(ros::Time::now().toSec());
    if (filter_.stats().resets != resets) ROS_WARN("localizer: %s", filter_.stats().last_warning.c_str());
  }

  void on_odom(const nav_msgs::Odometry& msg) {
    check_clock();
    const uint64_t resets = filter_.stats().resets;
    filter_.add_odometry(msg.header.stamp.toSec(), ros_glue::to_pose2d(msg.pose.pose));
    if (filter_.stats().resets != resets) ROS_WARN("localizer: %s", filter_.stats().last_warning.c_str());
    if (!filter_.initialized()) return;
    // map -> odom from the fused map -> base_link and odom -> base_link at the same stamp.
    const ros::Time stamp(filter_.time());
    // The filter's time stays put while its newest entry is a camera exposure past this odometry
    // sample: publish each instant once (tf2 warns of repeated data, and the pose would repeat).
    if (stamp == last_published_) return;
    last_published_ = stamp;
    if (publish_tf_)
      tf_.sendTransform(ros_glue::to_transform_stamped_msg(filter_.map_odom(), stamp, map_frame_, odom_frame_));
    geometry_msgs::PoseWithCovarianceStamped pose;
    pose.header.stamp = stamp;
    pose.header.frame_id = map_frame_;
    pose.pose.pose = ros_glue::to_pose_msg(filter_.map_base());
    ros_glue::to_covariance6(filter_.pose_covariance(), pose.pose.covariance);
    pose_pub_.publish(pose);
    const auto& x = filter_.state();
    const auto& P = filter_.covariance();
    odom_pub_.publish(ros_glue::to_odometry_msg(stamp, map_frame_, base_frame_, filter_.map_base(),
                                                filter_.pose_covariance(), x[3], x[4], P(3, 3), P(4, 4)));
  }

  void on_fix(const geometry_msgs::PoseWithCovarianceStamped& msg) {
    check_clock();
    if (!msg.header.frame_id.empty() && msg.header.frame_id != map_frame_) {
      ++wrong_frame_;
      ROS_WARN_THROTTLE(5.0, "localizer: fix in frame '%s' dropped: the triangulator must publish in '%s'",
                        msg.header.frame_id.c_str(), map_frame_.c_str());
      return;
    }
    const double t = msg.header.stamp.isZero() ? ros::Time::now().toSec() : msg.header.stamp.toSec();
    const auto fix = ros_glue::from_pose_fix_msg(msg);
    const auto result = filter_.add_position_fix(t, fix.p_m, fix.cov_m2);
    if (result == FusionFilter::FixResult::kAccepted || result == FusionFilter::FixResult::kInitialized) {
      fix_times_.push_back(ros::WallTime::now().toSec());
      if (use_fix_yaw_ && fix.has_yaw) filter_.add_yaw_fix(t, fix.yaw_rad, fix.yaw_var_rad2);
    }
    if (result == FusionFilter::FixResult::kInitialized) {
      const auto& st = filter_.stats();
      if (st.reinitializations > reinitializations_)
        ROS_WARN("localizer: %s", st.last_warning.c_str());
      else if (st.yaw_initializations > yaw_initializations_)
        ROS_INFO("localizer: yaw %.3f rad from the motion of the fixes and the odometry", filter_.map_base().yaw);
      else
        ROS_INFO("localizer: initialized from the first fix");
      reinitializations_ = st.reinitializations;
      yaw_initializations_ = st.yaw_initializations;
    }
  }

  // Returns an empty string on success, else what was wrong.
  std::string set_pose(const geometry_msgs::PoseWithCovarianceStamped& msg) {
    if (!msg.header.frame_id.empty() && msg.header.frame_id != map_frame_)
      return "pose must be given in the map frame '" + map_frame_ + "', not '" + msg.header.frame_id + "'";
    const double t = msg.header.stamp.isZero() ? ros::Time::now().toSec() : msg.header.stamp.toSec();
    if (const std::string bad = motion::check_pose_request(ros_glue::to_pose_request(msg), ros::Time::now().toSec());
        !bad.empty())
      return "refused, pose unchanged: " + bad;
    try {
      filter_.set_pose(t, ros_glue::to_pose2d(msg.pose.pose), ros_glue::from_covariance6_xyyaw(msg.pose.covariance));
    } catch (const std::exception& e) {
      return e.what();
    }
    ROS_INFO("localizer: pose set to (%.3f, %.3f, yaw %.3f)", msg.pose.pose.position.x, msg.pose.pose.position.y,
             filter_.map_base().yaw);
    return "";
  }

  bool on_set_pose(multicam_localization::SetPose::Request& req, multicam_localization::SetPose::Response& res) {
    const std::string error = set_pose(req.pose);
    res.success = error.empty();
    res.message = error.empty() ? "pose set" : error;
    return true;
  }

  void on_initialpose(const geometry_msgs::PoseWithCovarianceStamped& msg) {
    const std::string error = set_pose(msg);
    if (!error.empty()) ROS_WARN("localizer: initialpose ignored: %s", error.c_str());
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    const auto& s = filter_.stats();
    const double now = ros::WallTime::now().toSec();
    while (!fix_times_.empty() && fix_times_.front() < now - 5.0) fix_times_.pop_front();
    const double fix_rate = fix_times_.size() / 5.0 + cameras_.accepted_rate_hz(now);
    // The outputs are published on each odometry message: without wheel odometry there are none,
    // whatever the fixes do.
    if (odometry_wall_s_ < 0.0) odometry_wall_s_ = now;
    if (s.odometry_samples != odometry_seen_) odometry_seen_ = s.odometry_samples, odometry_wall_s_ = now;
    if (now - odometry_wall_s_ > 2.0)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                   "no wheel odometry for " + std::to_string(static_cast<int>(now - odometry_wall_s_)) +
                       " s (is wheel_odometry receiving wheel_ticks?): nothing is published; without wheels,"
                       " use the triangulator's pose (lab.launch fusion:=false)");
    else if (!filter_.initialized())
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, s.resets
                                                                ? "reset (" + s.last_warning + "): waiting for a fix"
                                                                : "waiting for the first fix or set_pose");
    else if (fix_rate == 0.0)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no accepted fix in 5 s: odometry only");
    else
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "fusing");
    stat.add("fix_rate_hz", fix_rate);
    stat.add("fixes_received", s.fixes_received);
    stat.add("fixes_accepted", s.fixes_accepted);
    stat.add("fixes_rejected_outlier", s.fixes_rejected_outlier);
    stat.add("fixes_rejected_too_old", s.fixes_rejected_too_old);
    stat.add("fixes_rejected_invalid", s.fixes_rejected_invalid);
    stat.add("fixes_wrong_frame", wrong_frame_);
    stat.add("late_measurements", s.late_measurements);
    stat.add("resets", s.resets);
    stat.add("reinitializations", s.reinitializations);
    stat.add("yaw_initializations", s.yaw_initializations);
    stat.add("last_mahalanobis", s.last_mahalanobis);
    stat.add("last_warning", s.last_warning);
    if (filter_.initialized()) {
      const auto P = filter_.pose_covariance();
      stat.add("x_std_m", std::sqrt(P(0, 0)));
      stat.add("y_std_m", std::sqrt(P(1, 1)));
      stat.add("yaw_std_rad", std::sqrt(P(2, 2)));
    }
    cameras_.diagnose(stat);
  }

  FusionFilter filter_;
  LocalizerCameras cameras_;
  bool use_fixes_ = true;
  ros::Time last_published_;
  uint64_t odometry_seen_ = 0;
  double odometry_wall_s_ = -1.0;
  std::string map_frame_, odom_frame_, base_frame_;
  bool publish_tf_ = true, use_fix_yaw_ = true;
  ros::Publisher pose_pub_, odom_pub_;
  ros::Subscriber odom_sub_, fix_sub_, initialpose_sub_;
  ros::ServiceServer set_pose_srv_;
  tf2_ros::TransformBroadcaster tf_;
  diagnostic_updater::Updater updater_;
  ros::Timer diag_timer_;
  std::deque<double> fix_times_;
  uint64_t wrong_frame_ = 0;
  uint64_t reinitializations_ = 0, yaw_initializations_ = 0;
};

class LocalizerNodelet : public BodyNodelet<Localizer> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::LocalizerNodelet, nodelet::Nodelet)
