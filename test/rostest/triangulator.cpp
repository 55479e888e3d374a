// rostest for the triangulator node: this node plays 3 cameras (latched camera_info, static tf
// map -> camN_optical and base_link -> marker, blobs at 10 Hz projected from a known moving marker, 8 ms stamp jitter
// between cameras) and checks what the node publishes against that truth.
#include "multicam_localization/geometry/rigid_transform.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <map>
#include <mutex>

using namespace mcl;

namespace {

camera::CameraCalibration calibration(const std::string& name) {
  camera::CameraCalibration c;
  c.camera_name = name;
  c.width = 1280;
  c.height = 720;
  c.K << 900, 0, 639.5, 0, 900, 359.5, 0, 0, 1;
  c.D = {-0.1, 0.03, 0.0, 0.0, 0.0};
  c.set_monocular_projection();
  return c;
}

Eigen::Vector3d truth_at(double t) { return {3.0 + 0.5 * std::cos(0.5 * t), 2.5 + 0.5 * std::sin(0.5 * t), 0.3}; }

struct Received {
  std::mutex m;
  std::vector<geometry_msgs::PointStamped> positions;
  std::vector<geometry_msgs::PoseWithCovarianceStamped> poses, base_poses;
  std::vector<diagnostic_msgs::DiagnosticStatus> diagnostics;
};

}  // namespace

TEST(Triangulator, FixesMatchTruthAndTooFewCamerasGiveADiagnostic) {
  ros::NodeHandle nh;
  Received rx;
  auto s1 = nh.subscribe<geometry_msgs::PointStamped>("position", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> l(rx.m);
    rx.positions.push_back(*m);
  });
  auto s2 = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>("pose", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> l(rx.m);
    rx.poses.push_back(*m);
  });
  auto s3 = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>("base_pose", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> l(rx.m);
    rx.base_poses.push_back(*m);
  });
  auto s4 = nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> l(rx.m);
    for (const auto& s : m->status)
      if (s.name.find("triangulator") != std::string::npos) rx.diagnostics.push_back(s);
  });
  ros::AsyncSpinner spinner(1);
  spinner.start();

  const std::vector<std::string> names{"cam1", "cam2", "cam3"};
  std::vector<camera::PinholeCamera> cams;
  std::vector<geometry::Transform> poses;
  std::vector<ros::Publisher> obs_pubs, info_pubs;
  tf2_ros::StaticTransformBroadcaster tf_broadcaster;
  std::vector<geometry_msgs::TransformStamped> tfs;
  const Eigen::Vector3d centre(3.0, 2.5, 0.3);
  for (size_t i = 0; i < names.size(); ++i) {
    const double a = 2 * M_PI * i / names.size() + 0.2;
    poses.push_back(geometry::look_at(centre + Eigen::Vector3d(3.5 * std::cos(a), 3.5 * std::sin(a), 2.0), centre));
    const auto calib = calibration(names[i]);
    cams.push_back(calib.pinhole());
    geometry_msgs::TransformStamped tf;
    tf.header.stamp = ros::Time::now();
    tf.header.frame_id = "map";
    tf.child_frame_id = names[i] + "_optical";
    tf.transform = ros_glue::to_transform_msg(poses[i]);
    tfs.push_back(tf);
    obs_pubs.push_back(nh.advertise<multicam_localization::Observations>(names[i] + "/blobs", 10));
    info_pubs.push_back(nh.advertise<sensor_msgs::CameraInfo>(names[i] + "/camera_info", 1, true));
    auto info = ros_glue::to_camera_info_msg(calib);
    info.header.frame_id = names[i] + "_optical";
    info_pubs.back().publish(info);
  }
  geometry_msgs::TransformStamped marker;  // the marker 0.25 m above and 5 cm ahead of base_link
  marker.header.stamp = ros::Time::now();
  marker.header.frame_id = "base_link";
  marker.child_frame_id = "marker";
  marker.transform.translation.x = 0.05;
  marker.transform.translation.z = 0.25;
  marker.transform.rotation.w = 1.0;
  tfs.push_back(marker);
  tf_broadcaster.sendTransform(tfs);
  // Wait for the node to connect.
  for (int k = 0; k < 100 && obs_pubs.back().getNumSubscribers() == 0; ++k) ros::Duration(0.05).sleep();
  ASSERT_GT(obs_pubs.back().getNumSubscribers(), 0u) << "triangulator did not subscribe";
  ros::Duration(0.5).sleep();  // tf and camera_info delivery

  std::map<double, Eigen::Vector3d> truth_by_stamp;
  // dz_m: the blob is that far below the marker (a person's jacket in its colour).
  auto publish_frame = [&](double t, size_t n_cameras, double dz_m = 0.0) {
    for (size_t i = 0; i < n_cameras; ++i) {
      detect::ObservationSet set;
      set.stamp_s = t + 0.004 * i;  // the cameras expose 4 ms apart (within the 30 ms window)
      set.frame_id = names[i] + "_optical";
      set.camera_name = names[i];
      set.image_width = 1280;
      set.image_height = 720;
      set.detector = "blob";
      detect::Observation o;
      o.class_name = "orange";
      const Eigen::Vector3d seen = truth_at(set.stamp_s) - Eigen::Vector3d(0, 0, dz_m);  // at its own instant
      o.pixel = *cams[i].project(geometry::invert(poses[i]) * seen);
      o.covariance_px2 = Eigen::Matrix2d::Identity() * 0.25;
      set.observations.push_back(o);
      detect::Observation other = o;  // a blob of another colour: must be ignored
      other.class_name = "green";
      other.pixel += Eigen::Vector2d(60, 20);
      set.observations.push_back(other);
      obs_pubs[i].publish(ros_glue::to_observations_msg(set));
    }
  };

  const double t0 = std::floor(ros::Time::now().toSec());
  for (int k = 0; k < 20; ++k) {  // 2 s at 10 Hz, 3 cameras
    const double t = t0 + 0.1 * k;
    truth_by_stamp[t] = truth_at(t);
    publish_frame(t, 3);
    ros::Duration(0.1).sleep();
  }
  ros::Duration(0.3).sleep();
  size_t fixes_with_three;
  {
    std::lock_guard<std::mutex> l(rx.m);
    fixes_with_three = rx.positions.size();
    EXPECT_GE(fixes_with_three, 18u);
    for (const auto& p : rx.positions) {
      EXPECT_EQ(p.header.frame_id, "map");
      const auto it = truth_by_stamp.lower_bound(p.header.stamp.toSec() - 1e-6);
      ASSERT_NE(it, truth_by_stamp.end());
      ASSERT_NEAR(it->first, p.header.stamp.toSec(), 1e-6);
      // The cameras expose up to 8 ms apart while the marker moves at 0.25 m/s (2 mm): each later
      // member is moved to the group's instant t from its previous frame (motion compensation), so
      // the fix must match truth_at(t) up to the image-plane interpolation (perspective: ~1e-5 m).
      EXPECT_NEAR(p.point.x, it->second.x(), 5e-5);
      EXPECT_NEAR(p.point.y, it->second.y(), 5e-5);
      EXPECT_NEAR(p.point.z, it->second.z(), 5e-5);
    }
    ASSERT_FALSE(rx.poses.empty());
    const auto& cov = rx.poses.back().pose.covariance;
    EXPECT_GT(cov[0], 0);
    EXPECT_GT(cov[7], 0);
    EXPECT_GT(cov[14], 0);
    EXPECT_LT(cov[0], 1e-4);  // a few mm standard deviation at 0.5 px
    EXPECT_EQ(cov[21], 1e6);  // orientation unknown
    EXPECT_EQ(rx.poses.back().pose.pose.orientation.w, 1.0);
    ASSERT_FALSE(rx.base_poses.empty());
    EXPECT_NEAR(rx.base_poses.back().pose.pose.position.z, 0.3 - 0.25, 5e-5);  // the fix's interpolation tolerance
    EXPECT_NEAR(rx.base_poses.back().pose.covariance[0] - rx.poses.back().pose.covariance[0], 0.05 * 0.05 / 2, 1e-9);
  }

  // Every camera sees a blob of the marker's class 0.45 m below it (a jacket): the cameras agree
  // on that point, but the marker is at tf base_link -> marker's height: no fix, counted.
  for (int k = 20; k < 30; ++k) {
    publish_frame(t0 + 0.1 * k, 3, 0.45);
    ros::Duration(0.1).sleep();
  }
  ros::Duration(1.2).sleep();
  {
    std::lock_guard<std::mutex> l(rx.m);
    EXPECT_EQ(rx.positions.size(), fixes_with_three) << "published a fix of the object 0.45 m below the marker";
    double off_height = 0;
    for (const auto& st : rx.diagnostics)
      for (const auto& kv : st.values)
        if (kv.key == "fixes away from the marker's height (dropped)") off_height = std::stod(kv.value);
    EXPECT_GE(off_height, 8) << "the dropped off-height fixes are not counted in diagnostics";
  }

  // Now only cam1 publishes: no fix, a WARN diagnostic saying why.
  for (int k = 30; k < 55; ++k) {
    publish_frame(t0 + 0.1 * k, 1);
    ros::Duration(0.1).sleep();
  }
  ros::Duration(1.2).sleep();
  std::lock_guard<std::mutex> l(rx.m);
  EXPECT_EQ(rx.positions.size(), fixes_with_three) << "published a fix from one camera";
  bool warned = false;
  for (const auto& s : rx.diagnostics)
    if (s.level == diagnostic_msgs::DiagnosticStatus::WARN && s.message.find("at least 2") != std::string::npos)
      warned = true;
  EXPECT_TRUE(warned) << "no WARN diagnostic about too few cameras (" << rx.diagnostics.size() << " statuses)";
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "triangulator_test");
  return RUN_ALL_TESTS();
}
