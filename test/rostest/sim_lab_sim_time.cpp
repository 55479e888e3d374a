// sim_lab under use_sim_time: its clock is /clock. Stamps follow the published clock, and when the
// clock stops, ticks stop and the robot stands still.
#include "multicam_localization/WheelTicks.h"

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>

namespace {

TEST(SimLabSimTime, FollowsThePublishedClock) {
  ros::NodeHandle nh;
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  std::vector<multicam_localization::WheelTicks> ticks;
  std::vector<geometry_msgs::PoseStamped> poses;
  auto s1 =
      nh.subscribe<multicam_localization::WheelTicks>("wheel_ticks", 1000, [&](const auto& m) { ticks.push_back(*m); });
  auto s2 =
      nh.subscribe<geometry_msgs::PoseStamped>("ground_truth/pose", 1000, [&](const auto& m) { poses.push_back(*m); });
  double now = 1000.0;
  auto run = [&](double wall_s, bool advance) {
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(wall_s);
    while (ros::WallTime::now() < until) {
      if (advance) now += 0.01;
      rosgraph_msgs::Clock c;
      c.clock = ros::Time(now);
      clock.publish(c);
      ros::spinOnce();
      ros::WallDuration(0.01).sleep();
    }
  };
  // Wait for the node (it starts once the clock is valid) and let it run on our clock.
  for (int i = 0; i < 60 && ticks.size() < 20; ++i) run(0.5, true);
  ASSERT_GE(ticks.size(), 20u) << "no wheel_ticks under use_sim_time";
  for (const auto& t : ticks) {
    EXPECT_GE(t.header.stamp.toSec(), 1000.0);
    EXPECT_LE(t.header.stamp.toSec(), now + 1e-6);
  }
  // Stop the clock: after the in-flight messages, nothing new, and the pose stands still.
  run(0.5, false);
  const size_t n_ticks = ticks.size();
  const double x = poses.back().pose.position.x;
  run(1.5, false);
  EXPECT_LE(ticks.size(), n_ticks + 1);
  EXPECT_DOUBLE_EQ(poses.back().pose.position.x, x);
  // Restart it: ticks flow again and the robot moves on.
  run(2.0, true);
  EXPECT_GE(ticks.size(), n_ticks + 20);
  EXPECT_NE(poses.back().pose.position.x, x);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_lab_sim_time_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
