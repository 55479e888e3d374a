// Gtest node for stereo_avoidance.test: waits for disparity and avoidance from the node running on
// the aloe pair (half size) and checks them against the calibration and aloeGT.png.
#include "multicam_localization/Avoidance.h"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/pfm.hpp"

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <stereo_msgs/DisparityImage.h>

#include <cmath>
#include <cstring>

TEST(StereoAvoidanceNode, PublishesDisparityMatchingGroundTruthAndAnAvoidanceResult) {
  ros::NodeHandle nh;
  stereo_msgs::DisparityImageConstPtr disparity;
  multicam_localization::AvoidanceConstPtr avoidance;
  auto ds = nh.subscribe<stereo_msgs::DisparityImage>("disparity", 1, [&](const auto& m) { disparity = m; });
  auto as = nh.subscribe<multicam_localization::Avoidance>("avoidance", 1, [&](const auto& m) { avoidance = m; });
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(90.0);
  while ((!disparity || !avoidance) && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  ASSERT_TRUE(disparity) << "no disparity within 90 s";
  ASSERT_TRUE(avoidance) << "no avoidance within 90 s";

  // config/stereo_aloe.yaml at scale 0.5: f = 3740 / 2, baseline 0.16 m, search 0..111 px.
  EXPECT_NEAR(disparity->f, 1870.0, 1e-3);
  EXPECT_NEAR(disparity->T, 0.16, 1e-6);
  EXPECT_FLOAT_EQ(disparity->min_disparity, 0.0f);
  EXPECT_FLOAT_EQ(disparity->max_disparity, 111.0f);
  EXPECT_FLOAT_EQ(disparity->delta_d, 1.0f / 16.0f);
  ASSERT_EQ(disparity->image.encoding, "32FC1");
  ASSERT_EQ(disparity->image.width, 641u);
  ASSERT_EQ(disparity->image.height, 555u);
  EXPECT_EQ(disparity->header.frame_id, "stereo_left_optical");
  EXPECT_EQ(disparity->header.stamp, disparity->image.header.stamp);

  cv::Mat d(555, 641, CV_32F);
  for (int y = 0; y < 555; ++y)
    std::memcpy(d.ptr<float>(y), &disparity->image.data[y * disparity->image.step], 641 * 4);
  // Invalid pixels are published as min_disparity - 1: back to NaN for the comparison.
  d.setTo(std::numeric_limits<float>::quiet_NaN(), d < disparity->min_disparity);
  const cv::Mat gt = mcl::stereo::read_ground_truth_disparity(std::string(MCL_OPENCV_DATA_DIR) + "/aloeGT.png", 0.5);
  const auto s = mcl::stereo::bad_pixel_stats(d, gt, cv::Rect(112, 0, 641 - 112, 555));
  EXPECT_LT(s.bad2, 0.16) << "bad-2 " << s.bad2;  // the core measures 13.7 % on this frame (test_stereo)
  EXPECT_GT(s.density, 0.9);

  EXPECT_LT(avoidance->chosen_cell, 9);
  EXPECT_FLOAT_EQ(avoidance->threat_distance_m, 6.0f);
  int finite = 0;
  for (int i = 0; i < 9; ++i) {
    EXPECT_GE(avoidance->occupancy[i], 0.0f);
    EXPECT_LE(avoidance->occupancy[i], 1.0f);
    finite += std::isfinite(avoidance->nearest_m[i]);
  }
  EXPECT_GE(finite, 6);
  EXPECT_LT(std::abs(avoidance->yaw_rad), 0.3);  // within the 641 px / f 1870 px field of view
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "stereo_avoidance_test");
  ros::NodeHandle nh;  // start the node before the tests
  return RUN_ALL_TESTS();
}
