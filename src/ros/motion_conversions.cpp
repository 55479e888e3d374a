#include "multicam_localization/ros/motion_conversions.hpp"

#include "multicam_localization/ros/param_checks.hpp"

#include <tf2/LinearMath/Quaternion.h>
#include <tf2/utils.h>

#include <cmath>

namespace mcl::ros_glue {

motion::Pose2D to_pose2d(const geometry_msgs::Pose& pose) {
  tf2::Quaternion q(pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w);
  if (q.length2() < 1e-12) q = tf2::Quaternion::getIdentity();
  q.normalize();
  return {pose.position.x, pose.position.y, tf2::getYaw(q)};
}

geometry_msgs::Pose to_pose_msg(const motion::Pose2D& pose) {
  geometry_msgs::Pose msg;
  msg.position.x = pose.x;
  msg.position.y = pose.y;
  msg.position.z = 0.0;
  msg.orientation.z = std::sin(0.5 * pose.yaw);
  msg.orientation.w = std::cos(0.5 * pose.yaw);
  return msg;
}

void to_covariance6(const Eigen::Matrix3d& cov, boost::array<double, 36>& out) {
  out.fill(0.0);
  const int idx[3] = {0, 1, 5};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[idx[r] * 6 + idx[c]] = cov(r, c);
  out[2 * 6 + 2] = kUnknownVariance;
  out[3 * 6 + 3] = kUnknownVariance;
  out[4 * 6 + 4] = kUnknownVariance;
}

Eigen::Matrix3d from_covariance6_xyyaw(const boost::array<double, 36>& in) {
  const int idx[3] = {0, 1, 5};
  Eigen::Matrix3d cov;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) cov(r, c) = in[idx[r] * 6 + idx[c]];
  return cov;
}

nav_msgs::Odometry to_odometry_msg(const ros::Time& stamp, const std::string& frame, const std::string& child,
                                   const motion::Pose2D& pose, const Eigen::Matrix3d& pose_cov, double v_mps,
                                   double w_radps, double var_v, double var_w) {
  nav_msgs::Odometry msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame;
  msg.child_frame_id = child;
  msg.pose.pose = to_pose_msg(pose);
  to_covariance6(pose_cov, msg.pose.covariance);
  // Twist in the child frame (REP-105): forward speed and yaw rate.
  msg.twist.twist.linear.x = v_mps;
  msg.twist.twist.angular.z = w_radps;
  Eigen::Matrix3d tw = Eigen::Matrix3d::Zero();
  tw(0, 0) = var_v;
  tw(1, 1) = 1e-9;  // no sideways motion for a differential drive (non-holonomic)
  tw(2, 2) = var_w;
  to_covariance6(tw, msg.twist.covariance);
  return msg;
}

geometry_msgs::TransformStamped to_transform_stamped_msg(const motion::Pose2D& pose, const ros::Time& stamp,
                                                         const std::string& parent, const std::string& child) {
  const geometry_msgs::Pose p = to_pose_msg(pose);
  geometry_msgs::Transform t;
  t.translation.x = p.position.x;
  t.translation.y = p.position.y;
  t.translation.z = 0.0;
  t.rotation = p.orientation;
  return to_transform_stamped_msg(t, stamp, parent, child);
}

PositionFix from_pose_fix_msg(const geometry_msgs::PoseWithCovarianceStamped& msg) {
  PositionFix fix;
  const auto& p = msg.pose.pose.position;
  fix.p_m = Eigen::Vector3d(p.x, p.y, p.z);
  const auto& c = msg.pose.covariance;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) fix.cov_m2(r, k) = c[r * 6 + k];
  const double yaw_var = c[35];
  const auto& q = msg.pose.pose.orientation;
  if (yaw_var > 0.0 && yaw_var < kMaxUsableYawVariance && (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) > 1e-12) {
    fix.has_yaw = true;
    fix.yaw_rad = to_pose2d(msg.pose.pose).yaw;
    fix.yaw_var_rad2 = yaw_var;
  }
  return fix;
}

void read_fusion_params(const ros::NodeHandle& pnh, motion::FusionParams& config) {
  // Each checked by name against its range (ros::param would take NaN or "fast" silently).
  config.history_length_s = checked_double_param(pnh, "history_length_s", config.history_length_s, 0.0, 60.0);
  config.mahalanobis_threshold =
      checked_double_param(pnh, "mahalanobis_threshold", config.mahalanobis_threshold, 0.0, 1e6, "0: no gate");
  config.time_jump_tolerance_s =
      checked_double_param(pnh, "time_jump_tolerance_s", config.time_jump_tolerance_s, 0.0, 3600.0);
  config.accel_noise_mps2 = checked_double_param(pnh, "accel_noise_mps2", config.accel_noise_mps2, 0.0, 100.0);
  config.angular_accel_noise_radps2 =
      checked_double_param(pnh, "angular_accel_noise_radps2", config.angular_accel_noise_radps2, 0.0, 100.0);
  config.initial_yaw_rad = checked_double_param(pnh, "initial_yaw_rad", config.initial_yaw_rad, -10.0, 10.0);
  config.initial_yaw_std_rad = checked_double_param(pnh, "initial_yaw_std_rad", config.initial_yaw_std_rad, 1e-6, 10.0);
  config.min_height_variance_m2 =
      checked_double_param(pnh, "min_height_variance_m2", config.min_height_variance_m2, 0.0, 1e6);
  config.yaw_from_motion_baseline_m =
      checked_double_param(pnh, "yaw_from_motion_baseline_m", config.yaw_from_motion_baseline_m, 0.0, 100.0);
  config.reinitialize_after_rejections =
      checked_int_param(pnh, "reinitialize_after_rejections", config.reinitialize_after_rejections, 0, 1000000);
  pnh.param("adapt_pixel_noise", config.pixel_noise.adapt, config.pixel_noise.adapt);
  pnh.param("estimate_wheel_scale", config.estimate_wheel_scale, config.estimate_wheel_scale);
  config.time_offset_hold_s = checked_double_param(pnh, "time_offset_hold_s", config.time_offset_hold_s, 0.0, 3600.0);
  config.min_velocity_interval_s =
      checked_double_param(pnh, "min_velocity_interval_s", config.min_velocity_interval_s, 0.0, 1.0);
}

motion::PoseRequest to_pose_request(const geometry_msgs::PoseWithCovarianceStamped& msg) {
  motion::PoseRequest r;
  const auto& p = msg.pose.pose;
  r.x_m = p.position.x;
  r.y_m = p.position.y;
  r.z_m = p.position.z;
  r.qx = p.orientation.x;
  r.qy = p.orientation.y;
  r.qz = p.orientation.z;
  r.qw = p.orientation.w;
  for (size_t i = 0; i < 36; ++i) r.covariance[i] = msg.pose.covariance[i];
  r.has_stamp = !msg.header.stamp.isZero();
  r.stamp_s = msg.header.stamp.toSec();
  return r;
}

}  // namespace mcl::ros_glue
