// Brings up sim_lab and checks, through real sockets and real topics: each camera's MJPEG stream
// and snapshot answer over HTTP with decodable 1280x720 JPEGs, wheel_ticks flow at ~50 Hz, the
// ground truth follows cmd_vel, the truth/ tf matches the written camera_info-free pose, and the
// camera_info files are written.
#include "multicam_localization/WheelTicks.h"
#include "multicam_localization/camera/camera_info.hpp"

#include <curl/curl.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <string>

namespace {

struct Fetch {
  std::string body;
  std::string content_type;
  long status = 0;
};

size_t on_data(char* data, size_t size, size_t n, void* user) {
  auto* out = static_cast<std::string*>(user);
  out->append(data, size * n);
  return size * n;
}

// GET url for at most timeout_ms (a stream never ends: the timeout is how we stop reading it).
Fetch fetch(const std::string& url, long timeout_ms) {
  Fetch f;
  CURL* curl = curl_easy_init();
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_data);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &f.body);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeout_ms);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_perform(curl);
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &f.status);
  char* ct = nullptr;
  curl_easy_getinfo(curl, CURLINFO_CONTENT_TYPE, &ct);
  if (ct) f.content_type = ct;
  curl_easy_cleanup(curl);
  return f;
}

std::string wait_for_url(const std::string& camera) {
  std::string url;
  for (int i = 0; i < 600 && ros::ok(); ++i) {
    if (ros::param::get("/sim_lab/" + camera + "/url", url)) return url;
    ros::Duration(0.1).sleep();
  }
  return url;
}

TEST(SimLab, EveryCameraStreamsAndSnapshotsOverHttp) {
  for (const std::string cam : {"cam1", "cam2", "cam3", "cam4"}) {
    const std::string url = wait_for_url(cam);
    ASSERT_FALSE(url.empty()) << "sim_lab never published ~" << cam << "/url";
    EXPECT_EQ(url.rfind("http://127.0.0.1:", 0), 0u) << url;
    // Stream: multipart parts keep coming (5 fps for 1.5 s: several frames).
    const Fetch stream = fetch(url, 1500);
    EXPECT_EQ(stream.status, 200);
    EXPECT_NE(stream.content_type.find("multipart/x-mixed-replace"), std::string::npos) << stream.content_type;
    size_t parts = 0;
    for (size_t pos = 0; (pos = stream.body.find("Content-Type: image/jpeg", pos)) != std::string::npos; ++pos) ++parts;
    EXPECT_GE(parts, 3u) << cam;
    // Snapshot: one whole JPEG of the camera's size.
    std::string snap_url = url;
    snap_url.replace(snap_url.find("action=stream"), std::string("action=stream").size(), "action=snapshot");
    const Fetch snap = fetch(snap_url, 5000);
    EXPECT_EQ(snap.status, 200);
    const std::vector<uint8_t> bytes(snap.body.begin(), snap.body.end());
    const cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << cam << " snapshot is not a decodable JPEG";
    EXPECT_EQ(img.cols, 1280);
    EXPECT_EQ(img.rows, 720);
  }
}

TEST(SimLab, TicksAndGroundTruthFlowAndFollowCmdVel) {
  ros::NodeHandle nh;
  std::vector<multicam_localization::WheelTicks> ticks;
  std::vector<geometry_msgs::PoseStamped> poses;
  auto s1 =
      nh.subscribe<multicam_localization::WheelTicks>("wheel_ticks", 100, [&](const auto& m) { ticks.push_back(*m); });
  auto s2 =
      nh.subscribe<geometry_msgs::PoseStamped>("ground_truth/pose", 100, [&](const auto& m) { poses.push_back(*m); });
  auto cmd = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(2.0);
  while (ros::WallTime::now() < until) {
    ros::spinOnce();
    ros::WallDuration(0.01).sleep();
  }
  // ~50 Hz for 2 s (generous bounds: the machine is shared).
  EXPECT_GE(ticks.size(), 40u);
  ASSERT_GE(poses.size(), 10u);
  EXPECT_EQ(poses.back().header.frame_id, "map");
  EXPECT_EQ(ticks.back().header.frame_id, "base_link");
  // The scripted robot moves forward: the left counter grows, the (inverted) right one falls.
  EXPECT_GT(ticks.back().left, ticks.front().left);
  EXPECT_LT(ticks.back().right, ticks.front().right);

  // Command a turn on the spot: position stays, heading changes.
  geometry_msgs::Twist twist;
  twist.angular.z = 0.8;
  for (int i = 0; i < 20; ++i) {
    cmd.publish(twist);
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  poses.clear();
  for (int i = 0; i < 20; ++i) {
    cmd.publish(twist);
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  ASSERT_GE(poses.size(), 10u);
  const auto& a = poses.front().pose;
  const auto& b = poses.back().pose;
  EXPECT_NEAR(a.position.x, b.position.x, 1e-6);
  EXPECT_NEAR(a.position.y, b.position.y, 1e-6);
  EXPECT_GT(std::abs(a.orientation.z - b.orientation.z) + std::abs(a.orientation.w - b.orientation.w), 0.05);
}

TEST(SimLab, TruthTfAndCameraInfoFiles) {
  ros::NodeHandle pnh("~");
  const std::string dir = pnh.param<std::string>("camera_info_dir", "");
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  for (const std::string cam : {"cam1", "cam2", "cam3", "cam4"}) {
    ASSERT_TRUE(buffer.canTransform("map", "truth/" + cam + "_optical", ros::Time(0), ros::Duration(10.0))) << cam;
    const auto tf = buffer.lookupTransform("map", "truth/" + cam + "_optical", ros::Time(0));
    EXPECT_NEAR(tf.transform.translation.z, 2.0, 0.15) << cam;
    const auto calib = mcl::camera::read_camera_info_file(dir + "/" + cam + ".yaml");
    EXPECT_EQ(calib.camera_name, cam);
    EXPECT_EQ(calib.width, 1280);
    EXPECT_NEAR(calib.K(0, 0), 1255.0, 15.0);
  }
  ASSERT_TRUE(buffer.canTransform("map", "truth/base_link", ros::Time(0), ros::Duration(5.0)));
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_lab_test");
  curl_global_init(CURL_GLOBAL_DEFAULT);
  ros::NodeHandle nh;
  const int rc = RUN_ALL_TESTS();
  curl_global_cleanup();
  return rc;
}
