#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

// Every field set to a value other than its default, so a field that a round trip drops fails.
mcl::detect::ObservationSet sample() {
  mcl::detect::ObservationSet s;
  s.stamp_s = 1234.5;
  s.frame_id = "cam2_optical";
  s.camera_name = "cam2";
  s.image_width = 1280;
  s.image_height = 720;
  s.detector = "apriltag";
  s.board_cols = 9;
  s.board_rows = 6;
  mcl::detect::Observation o;
  o.label = 17;
  o.class_name = "tag36h11";
  o.pixel = {640.25, 359.75};
  o.covariance_px2 << 0.04, 0.01, 0.01, 0.09;
  o.corners = {{600, 400}, {680, 400}, {680, 320}, {600, 320}};
  o.score = 0.8;
  o.area_px2 = 6400.5;
  s.observations.push_back(o);
  mcl::detect::Observation p;
  p.label = 3;
  p.class_name = "tag36h11";
  p.pixel = {100.5, 200.125};
  p.covariance_px2 << 0.25, -0.02, -0.02, 0.16;
  p.score = 0.55;
  p.area_px2 = 90.25;
  s.observations.push_back(p);
  return s;
}

void expect_same(const mcl::detect::ObservationSet& a, const mcl::detect::ObservationSet& b) {
  EXPECT_DOUBLE_EQ(a.stamp_s, b.stamp_s);
  EXPECT_EQ(a.frame_id, b.frame_id);
  EXPECT_EQ(a.camera_name, b.camera_name);
  EXPECT_EQ(a.image_width, b.image_width);
  EXPECT_EQ(a.image_height, b.image_height);
  EXPECT_EQ(a.detector, b.detector);
  EXPECT_EQ(a.board_cols, b.board_cols);
  EXPECT_EQ(a.board_rows, b.board_rows);
  ASSERT_EQ(a.observations.size(), b.observations.size());
  for (size_t k = 0; k < a.observations.size(); ++k) {
    SCOPED_TRACE("observation " + std::to_string(k));
    const auto &oa = a.observations[k], &ob = b.observations[k];
    EXPECT_EQ(oa.label, ob.label);
    EXPECT_EQ(oa.class_name, ob.class_name);
    EXPECT_EQ(oa.pixel, ob.pixel);
    EXPECT_EQ(oa.covariance_px2, ob.covariance_px2);
    ASSERT_EQ(oa.corners.size(), ob.corners.size());
    for (size_t i = 0; i < oa.corners.size(); ++i) EXPECT_EQ(oa.corners[i], ob.corners[i]);
    EXPECT_EQ(oa.score, ob.score);
    EXPECT_EQ(oa.area_px2, ob.area_px2);
  }
}

}  // namespace

TEST(Observation, JsonRoundTrip) {
  const auto s = sample();
  const nlohmann::json j = s;
  expect_same(s, j.get<mcl::detect::ObservationSet>());
  EXPECT_EQ(j["observations"][0]["corners_px"].size(), 4u);
}

TEST(Observation, RosMessageRoundTrip) {
  const auto s = sample();
  const auto msg = mcl::ros_glue::to_observations_msg(s);
  EXPECT_EQ(msg.header.frame_id, "cam2_optical");
  EXPECT_EQ(msg.observations[0].corners_px.size(), 8u);
  expect_same(s, mcl::ros_glue::from_observations_msg(msg));
}

TEST(Observation, MalformedJsonThrows) {
  EXPECT_THROW(nlohmann::json::parse(R"({"observations": [{"label": 1}]})").get<mcl::detect::ObservationSet>(),
               nlohmann::json::exception);
  EXPECT_THROW(nlohmann::json::parse(R"({"observations": [{"x_px": 1, "y_px": 2, "covariance_px2": [1]}]})")
                   .get<mcl::detect::ObservationSet>(),
               nlohmann::json::exception);
}

TEST(Observation, RollingShutterOffsetFromTheRowAndThroughJsonAndMessage) {
  auto s = sample();
  s.image_height = 720;
  s.observations[0].pixel.y() = 360.0;
  mcl::detect::set_rolling_shutter_offsets(s, 0.030);
  // Row 360 of 720 read out in 30 ms: exposed 15 ms after the stamp.
  EXPECT_NEAR(s.observations[0].exposure_offset_s, 0.015, 1e-12);
  EXPECT_NEAR(mcl::detect::exposure_time_s(s, s.observations[0]), s.stamp_s + 0.015, 1e-12);
  const nlohmann::json j = s;
  EXPECT_NEAR(j.get<mcl::detect::ObservationSet>().observations[0].exposure_offset_s, 0.015, 1e-12);
  EXPECT_NEAR(
      mcl::ros_glue::from_observations_msg(mcl::ros_glue::to_observations_msg(s)).observations[0].exposure_offset_s,
      0.015, 1e-12);
  mcl::detect::set_rolling_shutter_offsets(s, 0.0);
  EXPECT_EQ(s.observations[0].exposure_offset_s, 0.0);
  EXPECT_THROW(mcl::detect::set_rolling_shutter_offsets(s, -0.01), std::invalid_argument);
  s.image_height = 0;
  EXPECT_THROW(mcl::detect::set_rolling_shutter_offsets(s, 0.03), std::invalid_argument);
}
