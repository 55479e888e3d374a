// ROS conversions of the motion module: planar poses and the 3x3 <-> 6x6 covariance layout.
#include "multicam_localization/ros/motion_conversions.hpp"

#include <tf2/LinearMath/Quaternion.h>

#include <gtest/gtest.h>

using namespace mcl;

TEST(MotionConversions, YawAndCovarianceLayout) {
  const motion::Pose2D p{1.5, -2.0, 2.8};
  const auto msg = ros_glue::to_pose_msg(p);
  const auto back = ros_glue::to_pose2d(msg);
  EXPECT_NEAR(back.x, 1.5, 1e-12);
  EXPECT_NEAR(back.yaw, 2.8, 1e-12);
  // A quaternion with roll and pitch: only its yaw counts.
  geometry_msgs::Pose tilted;
  tf2::Quaternion q;
  q.setRPY(0.1, -0.05, -1.2);
  tilted.orientation.x = q.x();
  tilted.orientation.y = q.y();
  tilted.orientation.z = q.z();
  tilted.orientation.w = q.w();
  EXPECT_NEAR(ros_glue::to_pose2d(tilted).yaw, -1.2, 1e-9);

  Eigen::Matrix3d cov;
  cov << 1, 2, 3, 2, 5, 6, 3, 6, 9;
  boost::array<double, 36> c6;
  ros_glue::to_covariance6(cov, c6);
  EXPECT_EQ(c6[0], 1);
  EXPECT_EQ(c6[1], 2);
  EXPECT_EQ(c6[5], 3);   // (x, yaw)
  EXPECT_EQ(c6[30], 3);  // (yaw, x)
  EXPECT_EQ(c6[35], 9);
  EXPECT_EQ(c6[14], ros_glue::kUnknownVariance);  // z
  EXPECT_EQ((ros_glue::from_covariance6_xyyaw(c6) - cov).norm(), 0.0);
}

TEST(MotionConversions, FixMessageYawOnlyWhenGiven) {
  geometry_msgs::PoseWithCovarianceStamped m;
  m.pose.pose.position.x = 1;
  m.pose.pose.position.z = 1.65;
  m.pose.pose.orientation.w = 1;
  m.pose.covariance[0] = m.pose.covariance[7] = 1e-4;
  m.pose.covariance[14] = 4e-4;
  m.pose.covariance[1] = m.pose.covariance[6] = 2e-5;
  m.pose.covariance[35] = -1;  // orientation unknown
  auto fix = ros_glue::from_pose_fix_msg(m);
  EXPECT_FALSE(fix.has_yaw);
  EXPECT_EQ(fix.cov_m2(0, 1), 2e-5);
  EXPECT_EQ(fix.cov_m2(2, 2), 4e-4);
  EXPECT_EQ(fix.p_m.z(), 1.65);
  m.pose.covariance[35] = 0.01;
  fix = ros_glue::from_pose_fix_msg(m);
  EXPECT_TRUE(fix.has_yaw);
  EXPECT_EQ(fix.yaw_var_rad2, 0.01);
}
