// extrinsic_calibrator ~calibrate_rig end to end on the simulated lab with a waved ChArUco board:
// the four cameras' JPEG renders at common instants (with true camera_info), start, the board
// waved for 40 s, an anchor frame of cam1 without the board, stop; the anchored camera poses
// against the simulator's truth, tf_static, ~progress and the saved file (its .bak on the second run).
#include "multicam_localization/CalibrateRig.h"
#include "multicam_localization/RigCalibrationProgress.h"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/sim/waved_board.hpp"

#include "../common/extrinsic_calibrator_test.hpp"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_listener.h>
#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>
#include <atomic>

TEST(RigCalibrationSim, WavedBoardGivesTheTrueRigInMap) {
  RosTestNode node("rig_calibration_sim_test");
  ros::NodeHandle& nh = node.nh;
  std::string file;
  ASSERT_NO_FATAL_FAILURE(remove_saved_extrinsics(file));
  const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 1);
  const mcl::sim::WavedBoard board(lab);
  std::vector<ros::Publisher> image_pubs, info_pubs;
  for (int i = 0; i < lab.num_cameras(); ++i) {
    image_pubs.push_back(nh.advertise<sensor_msgs::Image>(lab.camera_name(i) + "/image_raw", 10));
    info_pubs.push_back(nh.advertise<sensor_msgs::CameraInfo>(lab.camera_name(i) + "/camera_info", 1, true));
    auto info = mcl::ros_glue::to_camera_info_msg(lab.calibration(i));
    info.header.frame_id = lab.camera_name(i) + "_optical";
    info_pubs.back().publish(info);
  }
  std::atomic<int> linked_max{0};
  auto progress = nh.subscribe<multicam_localization::RigCalibrationProgress>(
      "/extrinsic_calibrator/progress", 5, [&](const multicam_localization::RigCalibrationProgressConstPtr& m) {
        for (int n : m->linked_instants) linked_max = std::max(linked_max.load(), n);
      });
  ros::ServiceClient client =
      nh.serviceClient<multicam_localization::CalibrateRig>("/extrinsic_calibrator/calibrate_rig");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(30)));
  ros::Duration(1.5).sleep();
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);

  for (int run = 0; run < 2; ++run) {
    multicam_localization::CalibrateRig srv;
    srv.request.command = "stop";
    ASSERT_TRUE(client.call(srv));
    EXPECT_FALSE(srv.response.success);  // not collecting
    srv.request.command = "start";
    ASSERT_TRUE(client.call(srv));
    ASSERT_TRUE(srv.response.success) << srv.response.message;
    const ros::Time t0 = ros::Time::now();
    const int instants = run == 0 ? 80 : 40;
    for (int k = 0; k < instants; ++k) {
      const double t = 0.5 * k;
      for (int i = 0; i < lab.num_cameras(); ++i) {
        cv::Mat img = lab.render(i, t);
        board.draw(i, t, img);
        std_msgs::Header h;
        h.stamp = t0 + ros::Duration(t);
        h.frame_id = lab.camera_name(i) + "_optical";
        image_pubs[i].publish(
            cv_bridge::CvImage(h, "bgr8", cv::imdecode(lab.encode_jpeg(img), cv::IMREAD_COLOR)).toImageMsg());
      }
      ros::Duration(0.15).sleep();  // the node searches each frame as it arrives
    }
    // The anchor: cam1 sees the reference points and floor targets without the board in front.
    std_msgs::Header h;
    h.stamp = t0 + ros::Duration(0.5 * instants + 1.0);
    image_pubs[0].publish(
        cv_bridge::CvImage(h, "bgr8", cv::imdecode(lab.render_jpeg(0, 0.5 * instants + 1.0), cv::IMREAD_COLOR))
            .toImageMsg());
    ros::Duration(2.0).sleep();
    srv.request.command = "stop";
    ASSERT_TRUE(client.call(srv));
    ASSERT_TRUE(srv.response.success) << srv.response.message;
    std::printf("run %d: %s\n", run, srv.response.message.c_str());
    ASSERT_EQ(srv.response.transforms.size(), 4u) << srv.response.message;
    ros::Duration(1.0).sleep();  // tf_static reaches the listener after the answer
    // Run 0: 80 instants (40 s, one frame every 0.5 s: 19-32 views per camera); run 1, which only
    // checks the .bak, half as many.
    const double tol_m = run == 0 ? 0.012 : 0.03, tol_deg = run == 0 ? 0.15 : 0.6;
    for (int i = 0; i < lab.num_cameras(); ++i) {
      const Eigen::Isometry3d T = tf2::transformToEigen(srv.response.transforms[i].transform);
      const auto& truth = lab.T_map_camera(i);
      const double dt = (T.translation() - truth.translation()).norm();
      const double da = Eigen::AngleAxisd(T.linear().transpose() * truth.linear()).angle() * 180 / M_PI;
      std::printf("  %s: %d views, rms %.3f px, centre error %.2f mm, rotation error %.4f deg\n",
                  lab.camera_name(i).c_str(), srv.response.camera_views[i], srv.response.camera_rms_px[i], dt * 1e3,
                  da);
      // The anchor (one image of the floor targets, ~2 mm) and the few views bound the error.
      EXPECT_LT(dt, tol_m) << lab.camera_name(i);
      EXPECT_LT(da, tol_deg) << lab.camera_name(i);
      geometry_msgs::TransformStamped tf;
      ASSERT_NO_THROW(
          tf = buffer.lookupTransform("map", lab.camera_name(i) + "_optical", ros::Time(0), ros::Duration(5.0)));
      EXPECT_NEAR(tf.transform.translation.x, srv.response.transforms[i].transform.translation.x, 1e-6)
          << lab.camera_name(i);
      EXPECT_NEAR(tf.transform.translation.z, srv.response.transforms[i].transform.translation.z, 1e-6)
          << lab.camera_name(i);
    }
    EXPECT_EQ(mcl::geometry::read_camera_rig_file(file).size(), 4u);
    EXPECT_EQ(std::filesystem::exists(file + ".bak"), run == 1);
  }
  EXPECT_GT(linked_max.load(), 5);
}
