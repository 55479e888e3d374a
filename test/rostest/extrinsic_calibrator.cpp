// extrinsic_calibrator end to end: two cameras with known poses see six orange reference points on
// the floor (rendered here as projected discs); the service must recover both camera centres,
// publish tf_static, write the rig file, and refuse bad input without touching the saved file.
#include "multicam_localization/CalibrateExtrinsics.h"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include "../common/extrinsic_calibrator_test.hpp"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/transform_listener.h>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace geo = mcl::geometry;

namespace {

const std::vector<Eigen::Vector3d> kPoints{{0, 0, 0},     {3, 0, 0},     {0.5, 2.5, 0},
                                           {2.8, 2.2, 0}, {1.5, 1.2, 0}, {0.4, 1.3, 0}};

mcl::camera::CameraCalibration camera(const std::string& name) {
  mcl::camera::CameraCalibration c;
  c.camera_name = name;
  c.width = 1280;
  c.height = 720;
  c.K << 1100, 0, 640, 0, 1100, 360, 0, 0, 1;
  c.D = {-0.1, 0.03, 0, 0, 0};
  c.set_monocular_projection();
  return c;
}

cv::Mat render(const mcl::camera::CameraCalibration& c, const geo::Transform& T_camera_map) {
  cv::Mat img(c.height, c.width, CV_8UC3, cv::Scalar(110, 110, 110));
  const auto cam = c.pinhole();
  for (const auto& p : kPoints) {
    std::vector<cv::Point> poly;
    for (int k = 0; k < 64; ++k) {
      const double a = 2 * M_PI * k / 64;
      const auto uv = cam.project(T_camera_map * (p + 0.07 * Eigen::Vector3d(std::cos(a), std::sin(a), 0)));
      poly.emplace_back(static_cast<int>(std::lround(uv->x() * 16)), static_cast<int>(std::lround(uv->y() * 16)));
    }
    cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(0, 110, 255), cv::LINE_AA, 4);
  }
  return img;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST(ExtrinsicCalibrator, RecoversCamerasPublishesTfAndRefusesBadInput) {
  RosTestNode node("extrinsic_calibrator_test");
  ros::NodeHandle& nh = node.nh;
  std::string file;
  ASSERT_NO_FATAL_FAILURE(remove_saved_extrinsics(file));

  ros::ServiceClient client =
      nh.serviceClient<multicam_localization::CalibrateExtrinsics>("/extrinsic_calibrator/calibrate");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(20)));
  multicam_localization::CalibrateExtrinsics srv;
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("no image yet"), std::string::npos) << srv.response.message;
  EXPECT_FALSE(std::filesystem::exists(file));

  const std::vector<std::string> names{"cam1", "cam2"};
  const std::vector<Eigen::Vector3d> centres{{1.5, -2.6, 3.4}, {-1.8, 1.2, 3.4}};
  std::vector<ros::Publisher> image_pubs, info_pubs;
  std::vector<sensor_msgs::ImagePtr> images;
  std::vector<sensor_msgs::CameraInfo> infos;
  for (size_t i = 0; i < names.size(); ++i) {
    image_pubs.push_back(nh.advertise<sensor_msgs::Image>(names[i] + "/image_raw", 1, true));
    info_pubs.push_back(nh.advertise<sensor_msgs::CameraInfo>(names[i] + "/camera_info", 1, true));
    const auto c = camera(names[i]);
    const auto T_camera_map = geo::invert(geo::look_at(centres[i], {1.5, 1.2, 0}));
    std_msgs::Header h;
    h.stamp = ros::Time::now();
    h.frame_id = names[i] + "_optical";
    images.push_back(cv_bridge::CvImage(h, "bgr8", render(c, T_camera_map)).toImageMsg());
    auto info = mcl::ros_glue::to_camera_info_msg(c);
    info.header = h;
    infos.push_back(info);
    image_pubs[i].publish(images[i]);
    info_pubs[i].publish(infos[i]);
  }
  ros::Duration(1.5).sleep();  // latched: delivered once the node's subscribers connect

  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  ASSERT_TRUE(client.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  ASSERT_EQ(srv.response.camera_names.size(), 2u);
  for (size_t i = 0; i < names.size(); ++i) {
    const auto& c = srv.response.camera_centers[i];
    const double err = (Eigen::Vector3d(c.x, c.y, c.z) - centres[i]).norm();
    std::printf("%s: centre error %.2f mm, rms %.3f px\n", names[i].c_str(), err * 1e3, srv.response.camera_rms_px[i]);
    EXPECT_LT(err, 0.02);
    EXPECT_LT(srv.response.camera_rms_px[i], 0.5);
    // The new tf_static arrives after the response; until then the listener may still hold the
    // calibration the node published at start-up from a file of an earlier run.
    geometry_msgs::TransformStamped tf =
        buffer.lookupTransform("map", names[i] + "_optical", ros::Time(0), ros::Duration(3));
    for (const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(3.0);
         std::abs(tf.transform.translation.x - c.x) > 1e-6 && ros::WallTime::now() < end;) {
      ros::WallDuration(0.05).sleep();
      tf = buffer.lookupTransform("map", names[i] + "_optical", ros::Time(0));
    }
    EXPECT_NEAR(tf.transform.translation.x, c.x, 1e-6);
  }
  const auto rig = geo::read_camera_rig_file(file);  // the triangulator's rig format
  ASSERT_EQ(rig.size(), 2u);
  EXPECT_LT((rig[0].view.T_map_camera.translation() - centres[0]).norm(), 0.02);
  EXPECT_GT(rig[0].view.pose_covariance(0, 0), 0.0);
  const std::string saved = slurp(file);

  // Joint refinement keeps the answer.
  srv.request.refine_jointly = true;
  ASSERT_TRUE(client.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_LT((Eigen::Vector3d(srv.response.camera_centers[1].x, srv.response.camera_centers[1].y,
                             srv.response.camera_centers[1].z) -
             centres[1])
                .norm(),
            0.02);
  const std::string saved_joint = slurp(file);

  // Camera 2 now sees no reference point: refused, the saved file unchanged.
  std_msgs::Header h = images[1]->header;
  image_pubs[1].publish(
      cv_bridge::CvImage(h, "bgr8", cv::Mat(720, 1280, CV_8UC3, cv::Scalar(110, 110, 110))).toImageMsg());
  ros::Duration(0.5).sleep();
  srv.request.refine_jointly = false;
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("cam2"), std::string::npos) << srv.response.message;
  EXPECT_EQ(slurp(file), saved_joint);

  // Unknown camera and unknown method: refused.
  srv.request.cameras = {"cam9"};
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  srv.request.cameras = {"cam1"};
  srv.request.method = "magic";
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_EQ(slurp(file), saved_joint);
  EXPECT_FALSE(saved.empty());
}
