// The ROS glue's helpers that need no ROS master: parameter parsing (XmlRpc values as rosparam
// loads them from YAML), range checks and message conversions. Each error must name what is wrong.
#include "multicam_localization/ros/detect_params.hpp"
#include "multicam_localization/ros/motion_conversions.hpp"
#include "multicam_localization/ros/param_checks.hpp"
#include "multicam_localization/ros/triangulation_conversions.hpp"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rg = mcl::ros_glue;

namespace {

// The message of the exception f throws, or "" when it throws none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

XmlRpc::XmlRpcValue colour_class(const std::string& name) {
  XmlRpc::XmlRpcValue c;
  c["class_name"] = name;
  return c;
}

// hue_min, hue_max, sat_min, sat_max, val_min, val_max of c.
std::array<int, 6> hsv_of(const mcl::detect::ColourClass& c) {
  return {c.hue_min, c.hue_max, c.sat_min, c.sat_max, c.val_min, c.val_max};
}

}  // namespace

TEST(DetectParams, ColourClassesReadEveryKeyAndDefaultTheRest) {
  XmlRpc::XmlRpcValue list;
  list.setSize(2);
  list[0] = colour_class("head");
  list[0]["label"] = 7;
  list[0]["hue_min"] = 170;  // > hue_max: wraps through 0 (reds)
  list[0]["hue_max"] = 10;
  list[0]["sat_min"] = 100;
  list[0]["sat_max"] = 250;
  list[0]["val_min"] = 60;
  list[0]["val_max"] = 240;
  list[0]["circularity_min"] = 0.5;
  list[0]["min_area_px2"] = 35;  // an int where a double is expected: rosparam writes 35, not 35.0
  list[1] = colour_class("reference");

  const auto classes = rg::colour_classes_from_param(list);
  ASSERT_EQ(classes.size(), 2u);
  const auto& a = classes[0];
  EXPECT_EQ(a.label, 7);
  EXPECT_EQ(a.class_name, "head");
  EXPECT_EQ(hsv_of(a), (std::array<int, 6>{170, 10, 100, 250, 60, 240}));
  EXPECT_DOUBLE_EQ(a.circularity_min, 0.5);
  EXPECT_DOUBLE_EQ(a.min_area_px2, 35.0);
  // Unset keys: the label is the index, the HSV bounds the full range, the per-class thresholds
  // those of ColourClass (the detector's own).
  const auto& b = classes[1];
  const mcl::detect::ColourClass defaults;
  EXPECT_EQ(b.label, 1);
  EXPECT_EQ(b.class_name, "reference");
  EXPECT_EQ(hsv_of(b), (std::array<int, 6>{0, 179, 0, 255, 0, 255}));
  EXPECT_EQ(b.circularity_min, defaults.circularity_min);
  EXPECT_EQ(b.min_area_px2, defaults.min_area_px2);
}

TEST(DetectParams, MalformedColourClassesNameTheClassAndTheKey) {
  XmlRpc::XmlRpcValue not_a_list = colour_class("head");
  EXPECT_NE(error_of([&] { rg::colour_classes_from_param(not_a_list); }).find("list of maps"), std::string::npos);

  XmlRpc::XmlRpcValue list;
  list.setSize(2);
  list[0] = colour_class("head");
  list[1]["hue_min"] = 3;  // no class_name
  EXPECT_NE(error_of([&] { rg::colour_classes_from_param(list); }).find("colour class 1: class_name"),
            std::string::npos);

  list[1] = colour_class("reference");
  list[1]["hue_max"] = 12.5;
  EXPECT_NE(error_of([&] { rg::colour_classes_from_param(list); }).find("colour class 1: hue_max must be an integer"),
            std::string::npos);

  list[1]["hue_max"] = std::string("twelve");
  EXPECT_NE(error_of([&] { rg::colour_classes_from_param(list); }).find("hue_max must be a number"), std::string::npos);

  list[1] = XmlRpc::XmlRpcValue(std::string("reference"));
  EXPECT_NE(error_of([&] { rg::colour_classes_from_param(list); }).find("colour class 1: must be a map"),
            std::string::npos);
}

TEST(DetectParams, RoisAreRectanglesAndABadOneIsNamed) {
  XmlRpc::XmlRpcValue rois;
  rois.setSize(2);
  for (int i = 0; i < 2; ++i) rois[i].setSize(4);
  rois[0][0] = 10, rois[0][1] = 20, rois[0][2] = 300, rois[0][3] = 200;
  rois[1][0] = 0, rois[1][1] = 0.0, rois[1][2] = 64, rois[1][3] = 48.0;  // doubles as YAML may give them
  const auto r = rg::rois_from_param(rois);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0], cv::Rect(10, 20, 300, 200));
  EXPECT_EQ(r[1], cv::Rect(0, 0, 64, 48));

  XmlRpc::XmlRpcValue three;  // setSize only grows an array: a fresh one with 3 entries
  for (int k = 0; k < 3; ++k) three[k] = 1;
  rois[1] = three;
  EXPECT_NE(error_of([&] { rg::rois_from_param(rois); }).find("roi 1 must be [x, y, width, height]"),
            std::string::npos);
  XmlRpc::XmlRpcValue scalar(5);
  EXPECT_NE(error_of([&] { rg::rois_from_param(scalar); }).find("list of [x, y, width, height]"), std::string::npos);
}

TEST(ParamChecks, RangeIsInclusiveAndAnErrorNamesTheParameterAndTheRange) {
  EXPECT_NO_THROW(rg::check_param_range("~rate_hz", 0.0, 0.0, 120.0));
  EXPECT_NO_THROW(rg::check_param_range("~rate_hz", 120.0, 0.0, 120.0));
  const std::string above = error_of([] { rg::check_param_range("~rate_hz", 120.5, 0.0, 120.0, "0: every frame"); });
  EXPECT_NE(above.find("~rate_hz"), std::string::npos) << above;
  EXPECT_NE(above.find("120.5"), std::string::npos) << above;
  EXPECT_NE(above.find("[0, 120]"), std::string::npos) << above;
  EXPECT_NE(above.find("0: every frame"), std::string::npos) << above;
  EXPECT_NE(error_of([] { rg::check_param_range("~x", -1e-9, 0.0, 1.0); }).find("~x"), std::string::npos);
  EXPECT_NE(error_of([] { rg::check_param_range("~x", NAN, 0.0, 1.0); }).find("out of range"), std::string::npos);
  EXPECT_NE(error_of([] { rg::check_param_range("~x", INFINITY, 0.0, 1e300); }).find("out of range"),
            std::string::npos);
}

TEST(TriangulationConversions, PositionPoseCarriesTheCovarianceAndAnUnknownOrientation) {
  Eigen::Matrix3d C;
  C << 4e-6, 1e-7, -2e-7, 1e-7, 9e-6, 3e-7, -2e-7, 3e-7, 2.5e-5;
  const auto msg = rg::to_position_pose_msg({1.5, -0.25, 1.65}, C, ros::Time(12, 500000000), "map", 1e-4);
  EXPECT_EQ(msg.header.frame_id, "map");
  EXPECT_EQ(msg.header.stamp, ros::Time(12, 500000000));
  EXPECT_EQ(msg.pose.pose.position.x, 1.5);
  EXPECT_EQ(msg.pose.pose.position.y, -0.25);
  EXPECT_EQ(msg.pose.pose.position.z, 1.65);
  EXPECT_EQ(msg.pose.pose.orientation.x, 0.0);
  EXPECT_EQ(msg.pose.pose.orientation.y, 0.0);
  EXPECT_EQ(msg.pose.pose.orientation.z, 0.0);
  EXPECT_EQ(msg.pose.pose.orientation.w, 1.0);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) {
      const double expected = r < 3 && c < 3 ? C(r, c) : (r == c ? rg::kUnknownVariance : 0.0);
      EXPECT_EQ(msg.pose.covariance[r * 6 + c], expected) << r << ", " << c;
    }

  // A fixed-height fix has no z variance: the given one is published, so the matrix stays invertible.
  C(2, 2) = 0.0;
  const auto fixed = rg::to_position_pose_msg({1.5, -0.25, 1.65}, C, ros::Time(1), "map", 1e-4);
  EXPECT_EQ(fixed.pose.covariance[2 * 6 + 2], 1e-4);
  EXPECT_EQ(fixed.pose.covariance[0], C(0, 0));

  const auto point = rg::to_point_msg({0.5, 0.75, 2.0}, ros::Time(3), "map");
  EXPECT_EQ(point.header.frame_id, "map");
  EXPECT_EQ(point.header.stamp, ros::Time(3));
  EXPECT_EQ(point.point.x, 0.5);
  EXPECT_EQ(point.point.y, 0.75);
  EXPECT_EQ(point.point.z, 2.0);
}

// One builder for every TransformStamped: the same header whatever the pose type, and the pose
// the transform maps (p_parent = T * p_child).
TEST(TransformStamped, EveryOverloadFillsTheHeaderAndThePose) {
  const double yaw = 2.5;  // beyond pi/2: the quaternion's sign convention matters
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto from_geometry =
      rg::to_transform_stamped_msg(mcl::geometry::make_transform(R, {1.0, -2.0, 0.0}), ros::Time(7), "map", "odom");
  const auto from_pose2d =
      rg::to_transform_stamped_msg(mcl::motion::Pose2D{1.0, -2.0, yaw}, ros::Time(7), "map", "odom");
  for (const auto* t : {&from_geometry, &from_pose2d}) {
    EXPECT_EQ(t->header.stamp, ros::Time(7));
    EXPECT_EQ(t->header.frame_id, "map");
    EXPECT_EQ(t->child_frame_id, "odom");
    EXPECT_NEAR(t->transform.translation.x, 1.0, 1e-12);
    EXPECT_NEAR(t->transform.translation.y, -2.0, 1e-12);
    EXPECT_EQ(t->transform.translation.z, 0.0);
    const auto& q = t->transform.rotation;
    // The same rotation (q and -q are one): |<q, q_yaw>| = 1.
    EXPECT_NEAR(std::abs(q.w * std::cos(yaw / 2) + q.z * std::sin(yaw / 2)), 1.0, 1e-12);
    EXPECT_NEAR(q.x, 0.0, 1e-12);
    EXPECT_NEAR(q.y, 0.0, 1e-12);
  }
}
