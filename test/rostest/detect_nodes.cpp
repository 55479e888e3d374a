// The detector nodes as a user wires them: images published on <cam>/image_raw (raw) and
// <cam>/image_raw/compressed (JPEG), Observations checked for content, stamp, frame, camera name.
#include "../detect/render.hpp"
#include "multicam_localization/LearnColour.h"
#include "multicam_localization/Observations.h"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/geometry/triangulation.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <map>
#include <mutex>
#include <set>

namespace render = mcl::detect::test;

namespace {

struct Inbox {
  std::mutex m;
  std::vector<multicam_localization::Observations> msgs;
  void cb(const multicam_localization::Observations::ConstPtr& msg) {
    std::lock_guard<std::mutex> l(m);
    msgs.push_back(*msg);
  }
  size_t size() {
    std::lock_guard<std::mutex> l(m);
    return msgs.size();
  }
};

const double kDiscX = 500.3, kDiscY = 90.7, kDiscR = 14;

cv::Mat scene() {
  // A 9x6 board (squares of 40 px, inner corner (i, j) at (60 + 40 i, 160 + 40 j)) and an orange
  // disc above it on grey.
  const cv::Matx33d H(40, 0, 20, 0, 40, 120, 0, 0, 1);
  cv::Mat img = render::render_checkerboard(cv::Size(640, 480), 9, 6, H, 2);
  render::paint_disc(img, kDiscX, kDiscY, kDiscR, cv::Vec3b(0, 110, 255));
  return img;
}

}  // namespace

TEST(DetectNodes, ObservationsArriveWithTheImageStampFrameAndContent) {
  ros::NodeHandle nh;
  Inbox blobs1, corners1, blobs2, tags3, blobs4;
  auto s1 = nh.subscribe("/cam1/blobs", 10, &Inbox::cb, &blobs1);
  auto s2 = nh.subscribe("/cam1/corners", 10, &Inbox::cb, &corners1);
  auto s3 = nh.subscribe("/cam2/blobs", 10, &Inbox::cb, &blobs2);
  auto s4 = nh.subscribe("/cam3/tags", 10, &Inbox::cb, &tags3);
  auto s5 = nh.subscribe("/cam4/blobs", 10, &Inbox::cb, &blobs4);
  auto raw1 = nh.advertise<sensor_msgs::Image>("/cam1/image_raw", 2);
  auto jpeg2 = nh.advertise<sensor_msgs::CompressedImage>("/cam2/image_raw/compressed", 2);
  auto raw3 = nh.advertise<sensor_msgs::Image>("/cam3/image_raw", 2);
  auto raw4 = nh.advertise<sensor_msgs::Image>("/cam4/image_raw", 2);

  const cv::Mat img = scene();
  const cv::Mat tags = cv::imread(std::string(MCL_VISP_DATA_DIR) + "/ViSP-images/AprilTag/AprilTag.pgm");
  ASSERT_FALSE(tags.empty());
  mcl::ingest::JpegEncoder encoder;
  const std::vector<uint8_t> jpeg = encoder.encode(img, 90);

  std::map<std::string, std::set<uint64_t>> sent;  // frame -> stamps sent (ns)
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(40.0);
  int k = 0;
  while (ros::ok() && ros::WallTime::now() < deadline &&
         (blobs1.size() < 3 || corners1.size() < 3 || blobs2.size() < 3 || tags3.size() < 3 || blobs4.size() < 3)) {
    std_msgs::Header h;
    h.stamp = ros::Time(1700000000, 123456789 + k++);  // odd nanoseconds: must come back exactly
    for (const char* cam : {"cam1", "cam2", "cam3", "cam4"}) {
      h.frame_id = std::string(cam) + "_optical";
      sent[h.frame_id].insert(h.stamp.toNSec());
    }
    h.frame_id = "cam1_optical";
    raw1.publish(cv_bridge::CvImage(h, "bgr8", img).toImageMsg());
    h.frame_id = "cam3_optical";
    raw3.publish(cv_bridge::CvImage(h, "bgr8", tags).toImageMsg());
    h.frame_id = "cam4_optical";
    raw4.publish(cv_bridge::CvImage(h, "bgr8", img).toImageMsg());
    sensor_msgs::CompressedImage c;
    c.header = h;
    c.header.frame_id = "cam2_optical";
    c.format = "jpeg";
    c.data = jpeg;
    jpeg2.publish(c);
    ros::Duration(0.1).sleep();
  }
  auto check_common = [&](Inbox& box, const std::string& cam, const std::string& detector) {
    std::lock_guard<std::mutex> l(box.m);
    ASSERT_GE(box.msgs.size(), 3u) << cam << " " << detector;
    for (const auto& m : box.msgs) {
      EXPECT_EQ(m.header.frame_id, cam + "_optical");
      EXPECT_TRUE(sent[cam + "_optical"].count(m.header.stamp.toNSec())) << "stamp not one of the images'";
      EXPECT_EQ(m.camera_name, cam);
      EXPECT_EQ(m.detector, detector);
    }
  };
  check_common(blobs1, "cam1", "blob");
  check_common(corners1, "cam1", "checkerboard");
  check_common(blobs2, "cam2", "blob");
  check_common(tags3, "cam3", "apriltag");
  check_common(blobs4, "cam4", "blob");

  for (Inbox* box : {&blobs1, &blobs2, &blobs4}) {
    std::lock_guard<std::mutex> l(box->m);
    const auto& m = box->msgs.back();
    ASSERT_EQ(m.observations.size(), 1u);
    EXPECT_EQ(m.observations[0].class_name, "orange");
    EXPECT_NEAR(m.observations[0].x_px, kDiscX, 0.3);  // cam2: JPEG q90 decoded at 1/2
    EXPECT_NEAR(m.observations[0].y_px, kDiscY, 0.3);
    EXPECT_GT(m.observations[0].covariance_px2[0], 0);
    EXPECT_EQ(m.image_width, 640u);
  }
  {
    std::lock_guard<std::mutex> l(corners1.m);
    const auto& m = corners1.msgs.back();
    ASSERT_EQ(m.observations.size(), 54u);
    EXPECT_EQ(m.board_cols, 9u);
    EXPECT_NEAR(m.observations[0].x_px, 60, 0.2);
    EXPECT_NEAR(m.observations[0].y_px, 160, 0.2);
    EXPECT_NEAR(m.observations[53].x_px, 60 + 8 * 40, 0.2);
    EXPECT_NEAR(m.observations[53].y_px, 160 + 5 * 40, 0.2);
  }
  {
    std::lock_guard<std::mutex> l(tags3.m);
    EXPECT_EQ(tags3.msgs.back().observations.size(), 12u);
    EXPECT_EQ(tags3.msgs.back().observations[0].corners_px.size(), 8u);
  }
}

// blob_detector's ~learn_colour: a class learned from a box around a disc of a new colour in the
// last image, used at once (the disc then comes out under that class at its true centre), written
// atomically; a box outside the image answers success=false and changes nothing.
TEST(DetectNodes, LearnColourServiceLearnsAClassAndUsesIt) {
  ros::NodeHandle nh;
  Inbox blobs;
  auto sub = nh.subscribe("/cam1/blobs", 10, &Inbox::cb, &blobs);
  auto raw = nh.advertise<sensor_msgs::Image>("/cam1/image_raw", 2);
  cv::Mat img = scene();
  const double bx = 300.4, by = 420.6;
  render::paint_disc(img, bx, by, 15, cv::Vec3b(200, 60, 30));  // blue: no class of blob_classes.yaml
  auto client = nh.serviceClient<multicam_localization::LearnColour>("/cam1/blob_detector/learn_colour");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(30.0)));
  const std::string file =
      (std::filesystem::temp_directory_path() / ("mcl_learn_" + std::to_string(::getpid()) + ".yaml")).string();
  auto publish_until = [&](const std::function<bool()>& done) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20.0);
    while (ros::ok() && ros::WallTime::now() < deadline && !done()) {
      std_msgs::Header h;
      h.stamp = ros::Time::now();
      h.frame_id = "cam1_optical";
      raw.publish(cv_bridge::CvImage(h, "bgr8", img).toImageMsg());
      ros::Duration(0.1).sleep();
    }
  };
  publish_until([&] { return blobs.size() >= 2; });
  multicam_localization::LearnColour bad;
  bad.request.class_name = "blue";
  bad.request.roi_x = 630, bad.request.roi_y = 470, bad.request.roi_width = 40, bad.request.roi_height = 40;
  bad.request.classes_file = file;
  ASSERT_TRUE(client.call(bad));
  EXPECT_FALSE(bad.response.success);
  EXPECT_NE(bad.response.message.find("ROI"), std::string::npos) << bad.response.message;
  EXPECT_FALSE(std::filesystem::exists(file)) << "a failed learn writes nothing";
  multicam_localization::LearnColour srv;
  srv.request.class_name = "blue";
  srv.request.roi_x = 270, srv.request.roi_y = 390, srv.request.roi_width = 60, srv.request.roi_height = 60;
  srv.request.classes_file = file;
  ASSERT_TRUE(client.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  auto has_blue = [&] {
    std::lock_guard<std::mutex> l(blobs.m);
    for (const auto& o : blobs.msgs.back().observations)
      if (o.class_name == "blue") return true;
    return false;
  };
  publish_until(has_blue);
  ASSERT_TRUE(has_blue());
  {
    std::lock_guard<std::mutex> l(blobs.m);
    for (const auto& o : blobs.msgs.back().observations) {
      if (o.class_name != "blue") continue;
      EXPECT_NEAR(o.x_px, bx, 0.3);
      EXPECT_NEAR(o.y_px, by, 0.3);
    }
  }
  const auto classes = mcl::detect::read_colour_classes_file(file);
  ASSERT_EQ(classes.size(), 3u);  // orange, head, and the new class
  EXPECT_EQ(classes.back().class_name, "blue");
  std::filesystem::remove(file);
  std::filesystem::remove(file + ".bak");
}

// blob_detector with ~track_class head, answered as the localizer answers on marker_accepted: a
// head disc darker than the class's value floor (value 30 < 40, as after a light went off) is not
// found; the answers "no marker" lower the floor (ColourTracker::missed) until the disc comes out
// at its true centre; answers naming it then keep it. A node without ~track_class (cam1) never
// finds it.
TEST(DetectNodes, TrackedClassFollowsTheLightThroughTheLocalizersAnswers) {
  ros::NodeHandle nh;
  Inbox blobs6, blobs1;
  auto s6 = nh.subscribe("/cam6/blobs", 10, &Inbox::cb, &blobs6);
  auto s1 = nh.subscribe("/cam1/blobs", 10, &Inbox::cb, &blobs1);
  auto raw6 = nh.advertise<sensor_msgs::Image>("/cam6/image_raw", 2);
  auto raw1 = nh.advertise<sensor_msgs::Image>("/cam1/image_raw", 2);
  auto answers = nh.advertise<multicam_localization::Observations>("/cam6/marker_accepted", 10);
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(20, 20, 20));
  const double hx = 320.3, hy = 240.6;
  render::paint_disc(img, hx, hy, 15, cv::Vec3b(0, 30, 0));  // hue 60, saturation 255, value 30
  const ros::WallTime wait_for = ros::WallTime::now() + ros::WallDuration(20.0);
  while (ros::ok() && (answers.getNumSubscribers() == 0 || raw6.getNumSubscribers() == 0) &&
         ros::WallTime::now() < wait_for)
    ros::Duration(0.1).sleep();
  ASSERT_GT(answers.getNumSubscribers(), 0u) << "blob_detector with ~track_class subscribes to marker_accepted";
  auto head_in = [](const multicam_localization::Observations& m) -> const multicam_localization::Observation* {
    for (const auto& o : m.observations)
      if (o.class_name == "head") return &o;
    return nullptr;
  };
  int frames_without = 0, frames_with = 0;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(40.0);
  for (int k = 0; ros::ok() && ros::WallTime::now() < deadline && frames_with < 3; ++k) {
    std_msgs::Header h;
    h.stamp = ros::Time(1700000200, 1000 + k);
    h.frame_id = "cam6_optical";
    const size_t before6 = blobs6.size(), before1 = blobs1.size();
    raw6.publish(cv_bridge::CvImage(h, "bgr8", img).toImageMsg());
    raw1.publish(cv_bridge::CvImage(h, "bgr8", img).toImageMsg());
    const ros::WallTime frame_deadline = ros::WallTime::now() + ros::WallDuration(5.0);
    while (ros::ok() && (blobs6.size() == before6 || blobs1.size() == before1) && ros::WallTime::now() < frame_deadline)
      ros::Duration(0.01).sleep();
    ASSERT_GT(blobs6.size(), before6);
    multicam_localization::Observations frame, answer;
    {
      std::lock_guard<std::mutex> l(blobs6.m);
      frame = blobs6.msgs.back();
    }
    {
      std::lock_guard<std::mutex> l(blobs1.m);
      EXPECT_EQ(head_in(blobs1.msgs.back()), nullptr) << "frame " << k << ": the fixed class finds the dark head";
    }
    ASSERT_EQ(frame.header.stamp, h.stamp);
    answer.header = frame.header;
    answer.camera_name = frame.camera_name;
    if (const auto* head = head_in(frame)) {
      EXPECT_NEAR(head->x_px, hx, 0.5);
      EXPECT_NEAR(head->y_px, hy, 0.5);
      answer.observations.push_back(*head);
      ++frames_with;
    } else {
      EXPECT_EQ(frames_with, 0) << "once found, the answers naming it keep it";
      ++frames_without;
    }
    answers.publish(answer);
    ros::Duration(0.05).sleep();  // the answer reaches the node before the next frame
  }
  EXPECT_GE(frames_without, 2) << "the value floor 40 hides a value-30 disc at first";
  EXPECT_LE(frames_without, 6) << "two misses lower the floor x0.6 (40 -> 24)";
  EXPECT_EQ(frames_with, 3);
}

// The three detector nodes of detectors.launch on the simulated lab's camera 1 stream (JPEG q10, as
// mjpeg_camera passes it through; the blob node on the 1/2 decode), checked against the sim's truth:
// every reference disc and nothing else in `blobs`, all 54 board corners in `corners`, the tags with
// their ids and corners in libapriltag's order in `tags`.
TEST(DetectNodes, AllThreeDetectorsOnTheSimulatedLabsJpegStream) {
  const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 3);
  const double t_sim = 0.0;
  const std::vector<uint8_t> jpeg = lab.render_jpeg(0, t_sim);
  ros::NodeHandle nh;
  Inbox blobs, corners, tags;
  auto s1 = nh.subscribe("/cam5/blobs", 10, &Inbox::cb, &blobs);
  auto s2 = nh.subscribe("/cam5/corners", 10, &Inbox::cb, &corners);
  auto s3 = nh.subscribe("/cam5/tags", 10, &Inbox::cb, &tags);
  auto pub = nh.advertise<sensor_msgs::CompressedImage>("/cam5/image_raw/compressed", 2);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(60.0);
  sensor_msgs::CompressedImage c;
  c.header.frame_id = "cam1_optical";
  c.format = "jpeg";
  c.data = jpeg;
  int k = 0;
  while (ros::ok() && ros::WallTime::now() < deadline && (blobs.size() < 2 || corners.size() < 2 || tags.size() < 2)) {
    c.header.stamp = ros::Time(1700000100, 1000 + k++);
    pub.publish(c);
    ros::Duration(0.5).sleep();  // the board frame costs the checkerboard node ~1 s (sector-based fallback)
  }
  ASSERT_GE(blobs.size(), 2u);
  ASSERT_GE(corners.size(), 2u);
  ASSERT_GE(tags.size(), 2u);
  std::lock_guard<std::mutex> l1(blobs.m), l2(corners.m), l3(tags.m);
  const auto pinhole = lab.calibration(0).pinhole();
  const mcl::geometry::Transform T_camera_map = lab.T_map_camera(0).inverse();

  // Blobs: each orange detection is one reference disc (its image centre within 4 px: JPEG q10's
  // chroma blocks, see test_sim_detection), every disc in the image is found once.
  const auto& b = blobs.msgs.back();
  EXPECT_EQ(b.header.frame_id, "cam1_optical");
  EXPECT_EQ(b.camera_name, "cam5");
  EXPECT_EQ(b.image_width, 1280u);
  std::vector<int> hits(lab.reference_points().size(), 0);
  int orange = 0;
  for (const auto& o : b.observations) {
    if (o.class_name != "orange") continue;
    ++orange;
    for (size_t i = 0; i < lab.reference_points().size(); ++i) {
      const auto& rp = lab.reference_points()[i];
      const Eigen::Vector3d cc = T_camera_map * rp.position_m, n = T_camera_map.linear() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector2d truth = *pinhole.project(cc) + mcl::geometry::circle_centroid_offset_px(
                                                               pinhole, cc, n, lab.config().reference_point_radius_m);
      if (std::hypot(o.x_px - truth.x(), o.y_px - truth.y()) < 4.0) ++hits[i];
    }
  }
  int visible = 0;
  for (size_t i = 0; i < lab.reference_points().size(); ++i) {
    const auto uv = lab.project(0, lab.reference_points()[i].position_m);
    if (!uv || !pinhole.in_image(*uv, 15)) continue;
    ++visible;
    EXPECT_EQ(hits[i], 1) << "reference point " << lab.reference_points()[i].id;
  }
  EXPECT_GE(visible, 4);
  EXPECT_EQ(orange, visible) << "orange blobs that are no reference disc";

  // Corners: 54, each within 1.5 px of a distinct true board corner.
  const auto& cm = corners.msgs.back();
  ASSERT_EQ(cm.observations.size(), 54u);
  std::vector<Eigen::Vector2d> truth;
  for (const auto& p : lab.board_corners()) truth.push_back(*lab.project(0, p));
  std::set<size_t> used;
  double worst = 0;
  for (const auto& o : cm.observations) {
    size_t best = 0;
    double d = 1e9;
    for (size_t i = 0; i < truth.size(); ++i)
      if (const double e = std::hypot(o.x_px - truth[i].x(), o.y_px - truth[i].y()); e < d) d = e, best = i;
    used.insert(best);
    worst = std::max(worst, d);
  }
  EXPECT_EQ(used.size(), 54u);
  EXPECT_LT(worst, 1.5);

  // Tags: ids of the lab, corners (libapriltag's order) within 2.5 px of the truth.
  const auto& tm = tags.msgs.back();
  EXPECT_GE(tm.observations.size(), 1u);
  for (const auto& o : tm.observations) {
    const mcl::sim::TagTruth* tt = nullptr;
    for (const auto& t : lab.tags())
      if (t.id == o.label) tt = &t;
    ASSERT_TRUE(tt) << "tag id " << o.label << " is not in the lab";
    ASSERT_EQ(o.corners_px.size(), 8u);
    for (int q = 0; q < 4; ++q) {
      const Eigen::Vector2d uv = *lab.project(0, tt->corners_m[q]);
      EXPECT_LT(std::hypot(o.corners_px[2 * q] - uv.x(), o.corners_px[2 * q + 1] - uv.y()), 2.5)
          << "tag " << o.label << " corner " << q;
    }
  }
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "detect_nodes_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
