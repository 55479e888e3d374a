// intrinsic_calibrator end to end: opencv-doc's left01..14 published as image_raw, a real
// camera_info_manager serving set_camera_info and writing the camera's YAML file.
#include "multicam_localization/CalibrateIntrinsics.h"
#include "multicam_localization/camera/camera_info.hpp"

#include <camera_info_manager/camera_info_manager.h>
#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double progress_value(const diagnostic_msgs::DiagnosticStatus& st, const std::string& key) {
  for (const auto& kv : st.values)
    if (kv.key == key) return std::stod(kv.value);
  return -1;
}

}  // namespace

TEST(IntrinsicCalibrator, CollectsCalibratesSavesAndRefusesBadResults) {
  int argc = 0;
  ros::init(argc, nullptr, "intrinsic_calibrator_test");
  ros::NodeHandle nh;
  // The calibrator calls our set_camera_info while we wait in its ~calibrate: spin in the background.
  ros::AsyncSpinner spinner(2);
  spinner.start();
  std::mutex mutex;
  const std::string dir = "/tmp/mcl_intrinsic_rostest_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string file = dir + "/left.yaml";
  camera_info_manager::CameraInfoManager manager(nh, "left", "file://" + file);

  ros::Publisher pub = nh.advertise<sensor_msgs::Image>("image_raw", 20);
  diagnostic_msgs::DiagnosticStatus progress;
  bool have_progress = false;
  ros::Subscriber sub = nh.subscribe<diagnostic_msgs::DiagnosticStatus>(
      "/intrinsic_calibrator/progress", 5, [&](const diagnostic_msgs::DiagnosticStatusConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex);
        progress = *m;
        have_progress = true;
      });
  ros::ServiceClient calibrate =
      nh.serviceClient<multicam_localization::CalibrateIntrinsics>("/intrinsic_calibrator/calibrate");
  ros::ServiceClient strict =
      nh.serviceClient<multicam_localization::CalibrateIntrinsics>("/strict_calibrator/calibrate");
  ASSERT_TRUE(calibrate.waitForExistence(ros::Duration(20)));
  ASSERT_TRUE(strict.waitForExistence(ros::Duration(20)));

  // No views yet: refused with advice.
  multicam_localization::CalibrateIntrinsics srv;
  srv.request.save = true;
  ASSERT_TRUE(calibrate.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("no board views"), std::string::npos) << srv.response.message;
  EXPECT_FALSE(std::filesystem::exists(file));

  std::vector<cv::Mat> frames;
  for (int i = 1; i <= 14; ++i) {
    char path[128];
    std::snprintf(path, sizeof path, "%s/left%02d.jpg", MCL_OPENCV_DATA_DIR, i);
    if (std::filesystem::exists(path)) frames.push_back(cv::imread(path, cv::IMREAD_GRAYSCALE));
  }
  frames.push_back(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));  // no board
  while (pub.getNumSubscribers() < 2) ros::Duration(0.05).sleep();
  for (int round = 0; round < 2; ++round) {
    for (const auto& f : frames) {
      std_msgs::Header h;
      h.stamp = ros::Time::now();
      pub.publish(cv_bridge::CvImage(h, "mono8", f).toImageMsg());
      ros::Duration(0.15).sleep();  // one frame at a time: the worker keeps only the newest
    }
  }
  ros::Duration(1.0).sleep();
  const ros::Time until = ros::Time::now() + ros::Duration(5);
  while (ros::Time::now() < until && (!have_progress || progress_value(progress, "frames") < 2 * frames.size())) {
    ros::Duration(0.1).sleep();
  }
  ASSERT_TRUE(have_progress);
  const double views = progress_value(progress, "views");
  EXPECT_GE(views, 8);                                    // 13 boards, near-duplicates skipped
  EXPECT_GE(progress_value(progress, "duplicates"), 13);  // the second round adds nothing
  EXPECT_GE(progress_value(progress, "no_board"), 2);
  EXPECT_GT(progress_value(progress, "rms_estimate_px"), 0);

  // The strict calibrator's result exceeds its ~max_rms_px: refused, nothing written.
  ASSERT_TRUE(strict.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("max_rms_px"), std::string::npos) << srv.response.message;
  EXPECT_FALSE(std::filesystem::exists(file));

  ASSERT_TRUE(calibrate.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_LT(srv.response.rms_px, 0.5);
  EXPECT_NEAR(srv.response.camera_info.K[0], 535.9, 0.02 * 535.9);  // opencv-doc's left_intrinsics.yml
  ASSERT_TRUE(std::filesystem::exists(file));
  const auto saved = mcl::camera::read_camera_info_file(file);
  EXPECT_NEAR(saved.K(0, 0), srv.response.camera_info.K[0], 1e-6);
  EXPECT_EQ(saved.width, 640);

  // A refused calibration leaves the saved file as it was.
  const std::string before = slurp(file);
  ASSERT_TRUE(strict.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_EQ(slurp(file), before);

  // dynamic_reconfigure (cfg/IntrinsicCalibrator.cfg): loosening the strict calibrator's
  // max_rms_px makes the same views pass; tightening the other one's makes them fail.
  const auto set_max_rms = [&](const std::string& node, double value) {
    dynamic_reconfigure::Reconfigure rc;
    dynamic_reconfigure::DoubleParameter p;
    p.name = "max_rms_px";
    p.value = value;
    rc.request.config.doubles.push_back(p);
    EXPECT_TRUE(ros::service::call(node + "/set_parameters", rc)) << node;
    for (const auto& d : rc.response.config.doubles)
      if (d.name == "max_rms_px") EXPECT_DOUBLE_EQ(d.value, value);
  };
  set_max_rms("/strict_calibrator", 1.0);
  ASSERT_TRUE(strict.call(srv));
  EXPECT_TRUE(srv.response.success) << srv.response.message;
  set_max_rms("/intrinsic_calibrator", 0.01);
  ASSERT_TRUE(calibrate.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("max_rms_px 0.01"), std::string::npos) << srv.response.message;
  std::filesystem::remove_all(dir);
}
