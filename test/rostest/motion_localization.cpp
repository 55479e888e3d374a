// Rostest: wheel_odometry + localizer driven by a known trajectory under use_sim_time. The test
// publishes /clock, raw encoder counters (wrapping int32, right inverted) and late marker fixes,
// then checks odom, tf map -> odom -> base_link and ~pose against the ground truth, ~set_pose's
// error handling, and the reset on a backwards clock jump.
#include "../motion/synthetic_run.hpp"
#include "multicam_localization/SetPose.h"
#include "multicam_localization/WheelTicks.h"
#include "multicam_localization/motion/robot_params.hpp"
#include "multicam_localization/ros/motion_conversions.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <gtest/gtest.h>

#include <mutex>

namespace syn = mcl::motion::synthetic;
using mcl::motion::Pose2D;

namespace {

const double kT0 = 100.0;  // sim time of the run's start

struct Received {
  std::mutex mutex;
  nav_msgs::Odometry odom;
  geometry_msgs::PoseWithCovarianceStamped pose;
  int odom_count = 0, pose_count = 0;
  double max_fixes_accepted = 0;
};

bool wait_for(const std::function<bool()>& cond, double wall_s) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(wall_s);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (cond()) return true;
    ros::WallDuration(0.01).sleep();
  }
  return cond();
}

}  // namespace

TEST(MotionLocalization, FollowsTheTrajectoryAndResetsOnTimeJump) {
  ros::NodeHandle nh;
  const auto robot = mcl::motion::read_robot_params_file(std::string(MCL_SOURCE_DIR) + "/config/robot.yaml");
  syn::RunParams rc;
  rc.duration_s = 12.0;
  rc.start = Pose2D{1.0, 1.0, 0.3};
  const syn::Run run = syn::simulate(robot, rc);

  Received rx;
  auto clock_pub = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  auto ticks_pub = nh.advertise<multicam_localization::WheelTicks>("wheel_ticks", 100);
  auto fix_pub = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("pose", 50);
  auto odom_sub = nh.subscribe<nav_msgs::Odometry>("odom", 100, [&](const nav_msgs::Odometry::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.odom = *m;
    ++rx.odom_count;
  });
  auto pose_sub = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>(
      "localizer/pose", 100, [&](const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(rx.mutex);
        rx.pose = *m;
        ++rx.pose_count;
      });
  auto diag_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
        for (const auto& st : m->status)
          for (const auto& kv : st.values)
            if (st.name.find("fusion") != std::string::npos && kv.key == "fixes_accepted") {
              std::lock_guard<std::mutex> lock(rx.mutex);
              rx.max_fixes_accepted = std::max(rx.max_fixes_accepted, std::stod(kv.value));
            }
      });
  tf2_ros::Buffer tf_buffer(ros::Duration(30.0));
  tf2_ros::TransformListener tf_listener(tf_buffer);
  ros::AsyncSpinner spinner(2);
  spinner.start();

  auto publish_clock = [&](double t) {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t);
    clock_pub.publish(c);
  };
  ASSERT_TRUE(wait_for(
      [&] {
        return ticks_pub.getNumSubscribers() > 0 && fix_pub.getNumSubscribers() > 0 &&
               clock_pub.getNumSubscribers() >= 2;
      },
      30.0))
      << "wheel_odometry / localizer did not subscribe";
  ASSERT_TRUE(wait_for([&] { return ros::service::exists("localizer/set_pose", false); }, 30.0));
  publish_clock(kT0 - 0.1);
  ros::WallDuration(0.3).sleep();

  auto fix_msg = [&](double t, const Eigen::Vector3d& p, const Eigen::Matrix3d& cov) {
    geometry_msgs::PoseWithCovarianceStamped m;
    m.header.stamp = ros::Time(t);
    m.header.frame_id = "map";
    m.pose.pose.position.x = p.x();
    m.pose.pose.position.y = p.y();
    m.pose.pose.position.z = p.z();
    m.pose.pose.orientation.w = 1.0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.pose.covariance[r * 6 + c] = cov(r, c);
    m.pose.covariance[21] = m.pose.covariance[28] = m.pose.covariance[35] = -1.0;  // orientation unknown
    return m;
  };

  size_t next_fix = 0;
  for (size_t i = 0; i < run.ticks.size(); ++i) {
    const double t = kT0 + run.ticks[i].t;
    publish_clock(t);
    while (next_fix < run.fixes.size() && run.fixes[next_fix].arrival_t <= run.ticks[i].t) {
      const auto& f = run.fixes[next_fix++];
      fix_pub.publish(fix_msg(kT0 + f.t, f.p, f.cov));
    }
    multicam_localization::WheelTicks ticks;
    ticks.header.stamp = ros::Time(t);
    ticks.header.frame_id = "base_link";
    ticks.left = run.ticks[i].left;
    ticks.right = run.ticks[i].right;
    ticks_pub.publish(ticks);
    ros::WallDuration(0.01).sleep();  // 2x real time
  }
  const double t_end = kT0 + run.ticks.back().t;
  ASSERT_TRUE(wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(rx.mutex);
        return rx.odom.header.stamp.toSec() >= t_end - 1e-6 && rx.pose.header.stamp.toSec() >= t_end - 1e-6;
      },
      60.0))
      << "odom / ~pose did not reach the end of the run (" << t_end << "): odom at " << rx.odom.header.stamp.toSec()
      << " (" << rx.odom_count << " msgs), ~pose at " << rx.pose.header.stamp.toSec() << " (" << rx.pose_count
      << " msgs)";

  const Pose2D truth_end = run.truth.back();
  {
    std::lock_guard<std::mutex> lock(rx.mutex);
    EXPECT_GT(rx.odom_count, 500);
    EXPECT_EQ(rx.odom.header.frame_id, "odom");
    EXPECT_EQ(rx.odom.child_frame_id, "base_link");
    // Odometry alone, relative to the start, against the truth relative to the start.
    const Pose2D odom_truth = mcl::motion::relative(run.truth.front(), truth_end);
    const Pose2D odom = mcl::ros_glue::to_pose2d(rx.odom.pose.pose);
    EXPECT_NEAR(odom.x, odom_truth.x, 0.05);
    EXPECT_NEAR(odom.y, odom_truth.y, 0.05);
    EXPECT_NEAR(mcl::motion::wrap_angle(odom.yaw - odom_truth.yaw), 0.0, 0.05);
    EXPECT_GT(rx.odom.pose.covariance[0], 0.0);
    // The fused pose in map.
    const Pose2D fused = mcl::ros_glue::to_pose2d(rx.pose.pose.pose);
    EXPECT_EQ(rx.pose.header.frame_id, "map");
    EXPECT_NEAR(fused.x, truth_end.x, 0.03);
    EXPECT_NEAR(fused.y, truth_end.y, 0.03);
    EXPECT_NEAR(mcl::motion::wrap_angle(fused.yaw - truth_end.yaw), 0.0, 0.05);
    EXPECT_GT(rx.pose.pose.covariance[0], 0.0);
    EXPECT_LT(rx.pose.pose.covariance[0], 0.03 * 0.03);
  }
  // tf: map -> odom (localizer) composed with odom -> base_link (wheel odometry).
  geometry_msgs::TransformStamped T;
  ASSERT_NO_THROW(T = tf_buffer.lookupTransform("map", "base_link", ros::Time(t_end), ros::Duration(2.0)));
  EXPECT_NEAR(T.transform.translation.x, truth_end.x, 0.03);
  EXPECT_NEAR(T.transform.translation.y, truth_end.y, 0.03);
  geometry_msgs::TransformStamped T_odom;
  ASSERT_NO_THROW(T_odom = tf_buffer.lookupTransform("map", "odom", ros::Time(t_end), ros::Duration(2.0)));
  EXPECT_NEAR(T_odom.transform.translation.x, run.truth.front().x, 0.05);  // odom started at the true start

  // Diagnostics report the fusion.
  EXPECT_TRUE(wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(rx.mutex);
        return rx.max_fixes_accepted > 50;
      },
      20.0))
      << "no localizer diagnostics with accepted fixes";

  // ~set_pose: wrong frame and bad covariance are refused, a good pose is taken.
  multicam_localization::SetPose srv;
  srv.request.pose = fix_msg(t_end, Eigen::Vector3d(2.0, 3.0, 0.0), Eigen::Matrix3d::Identity() * 1e-4);
  srv.request.pose.header.frame_id = "odom";
  ASSERT_TRUE(ros::service::call("localizer/set_pose", srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("map"), std::string::npos) << srv.response.message;
  srv.request.pose.header.frame_id = "map";
  srv.request.pose.pose.covariance.fill(0.0);
  ASSERT_TRUE(ros::service::call("localizer/set_pose", srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("variance"), std::string::npos) << srv.response.message;

  // Backwards clock jump (a rosbag loop): the localizer resets, and the next fix, 1.5 m away from
  // the old estimate (an outlier before the reset), initializes it.
  const double t_jump = kT0 + 1.0;
  publish_clock(t_jump);
  ros::WallDuration(0.1).sleep();
  const Eigen::Vector3d far_fix(truth_end.x + 1.5, truth_end.y, robot.marker_offset_m.z());
  fix_pub.publish(fix_msg(t_jump, far_fix, Eigen::Matrix3d::Identity() * 1e-4));
  ros::WallDuration(0.1).sleep();
  for (int k = 1; k <= 5; ++k) {
    const double t = t_jump + 0.02 * k;
    publish_clock(t);
    multicam_localization::WheelTicks ticks;
    ticks.header.stamp = ros::Time(t);
    ticks.left = run.ticks.back().left;
    ticks.right = run.ticks.back().right;
    ticks_pub.publish(ticks);
    ros::WallDuration(0.02).sleep();
  }
  EXPECT_TRUE(wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(rx.mutex);
        return rx.pose.header.stamp.toSec() < t_end - 1.0 &&
               std::abs(rx.pose.pose.pose.position.x - far_fix.x()) < 0.02;
      },
      20.0))
      << "localizer did not reset on the backwards jump";
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "motion_localization_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
