// extrinsic_calibrator end to end on the simulated lab: the four cameras' quality-10 JPEG renders
// (decoded, as the camera node publishes them) and true camera_info; the node is configured like
// the demo (config/sim/reference_points.yaml with its board and tags, default method). Each
// method's camera centres and rotations are checked against the simulator's truth, through the
// service response, tf_static and the saved rig file.
#include "multicam_localization/CalibrateExtrinsics.h"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/sim/lab.hpp"

#include "../common/extrinsic_calibrator_test.hpp"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/transform_listener.h>
#include <opencv2/imgcodecs.hpp>

namespace geo = mcl::geometry;

TEST(ExtrinsicCalibratorSim, TagsAndAllTargetsMatchTheSimulatorTruth) {
  RosTestNode node("extrinsic_calibrator_sim_test");
  ros::NodeHandle& nh = node.nh;
  std::string file;
  ASSERT_NO_FATAL_FAILURE(remove_saved_extrinsics(file));

  const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 1);
  std::vector<ros::Publisher> image_pubs, info_pubs;
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const std::string name = lab.camera_name(i);
    image_pubs.push_back(nh.advertise<sensor_msgs::Image>(name + "/image_raw", 1, true));
    info_pubs.push_back(nh.advertise<sensor_msgs::CameraInfo>(name + "/camera_info", 1, true));
    std_msgs::Header h;
    h.stamp = ros::Time::now();
    h.frame_id = name + "_optical";
    const cv::Mat bgr = cv::imdecode(lab.render_jpeg(i, 0.0), cv::IMREAD_COLOR);
    image_pubs.back().publish(cv_bridge::CvImage(h, "bgr8", bgr).toImageMsg());
    auto info = mcl::ros_glue::to_camera_info_msg(lab.calibration(i));
    info.header = h;
    info_pubs.back().publish(info);
  }
  ros::ServiceClient client =
      nh.serviceClient<multicam_localization::CalibrateExtrinsics>("/extrinsic_calibrator/calibrate");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(30)));
  ros::Duration(1.5).sleep();  // latched: delivered once the node's subscribers connect
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);

  // method, joint refinement, centre tolerance (mm), rotation tolerance (deg): tags alone are 12-16
  // corners (~1-4 mm), all targets together (the default) meet the 5 mm / 0.1 deg target, with or
  // without the joint refinement.
  const std::vector<std::tuple<std::string, bool, double, double>> cases{
      {"tags", false, 12.0, 0.15}, {"", false, 5.0, 0.1}, {"", true, 5.0, 0.1}};
  for (const auto& [method, joint, tol_mm, tol_deg] : cases) {
    multicam_localization::CalibrateExtrinsics srv;
    srv.request.method = method;
    srv.request.refine_jointly = joint;
    ASSERT_TRUE(client.call(srv));
    ASSERT_TRUE(srv.response.success) << srv.response.message;
    ASSERT_EQ(srv.response.camera_names.size(), 4u);
    const auto rig = geo::read_camera_rig_file(file);
    ASSERT_EQ(rig.size(), 4u);
    for (int i = 0; i < lab.num_cameras(); ++i) {
      const auto& truth = lab.T_map_camera(i);
      const auto& c = srv.response.camera_centers[i];
      const double centre_mm = (Eigen::Vector3d(c.x, c.y, c.z) - truth.translation()).norm() * 1e3;
      // tf_static carries this call's answer once the re-latched message arrives.
      geo::Transform T = geo::Transform::Identity();
      for (int attempt = 0; attempt < 50; ++attempt) {
        const auto tf = buffer.lookupTransform("map", lab.camera_name(i) + "_optical", ros::Time(0), ros::Duration(3));
        T = mcl::ros_glue::from_transform_msg(tf.transform);
        if ((T.translation() - Eigen::Vector3d(c.x, c.y, c.z)).norm() < 1e-6) break;
        ros::Duration(0.1).sleep();
      }
      EXPECT_LT((T.translation() - Eigen::Vector3d(c.x, c.y, c.z)).norm(), 1e-6) << "tf_static is not the answer";
      const double rot_deg = geo::rotation_angle_between(T.linear(), truth.linear()) * 180 / M_PI;
      std::printf("%s %-4s%s: centre error %.2f mm, rotation error %.4f deg, rms %.3f px\n", lab.camera_name(i).c_str(),
                  method.empty() ? "all" : method.c_str(), joint ? "+joint" : "", centre_mm, rot_deg,
                  srv.response.camera_rms_px[i]);
      EXPECT_LT(centre_mm, tol_mm) << lab.camera_name(i) << " " << method;
      EXPECT_LT(rot_deg, tol_deg) << lab.camera_name(i) << " " << method;
      EXPECT_LT((rig[i].view.T_map_camera.translation() - truth.translation()).norm() * 1e3, tol_mm);
    }
  }
}
