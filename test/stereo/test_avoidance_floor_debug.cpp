// Avoidance grid with floor removal (closed-form floor disparities of a level and of a pitched
// camera) and the debug drawing (colours, grid, chosen cell, invalid pixels) checked pixel by pixel.
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace ms = mcl::stereo;

namespace {

// 320x240, f = 300 px, baseline 0.1 m, principal point at the centre.
ms::RectifiedGeometry geometry() {
  return ms::rectified_geometry(ms::rectified_pair_calibration(320, 240, 300.0, 159.5, 119.5, 0.1, 159.5));
}

// Disparity of the floor seen by a camera `h` m above it, pitched down by `pitch` rad (optical
// frame: y down, z forward): the floor is n . P + h = 0 with n = (0, -cos, -sin) (up in optical).
// A ray r(u, v) meets it at Z = h / -(n . r); NaN above the horizon.
cv::Mat floor_disparity(const ms::RectifiedGeometry& g, double h, double pitch) {
  cv::Mat d(g.height, g.width, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const cv::Vec3d n(0.0, -std::cos(pitch), -std::sin(pitch));
  for (int v = 0; v < g.height; ++v)
    for (int u = 0; u < g.width; ++u) {
      const cv::Vec3d r((u - g.cx) / g.fx, (v - g.cy) / g.fy, 1.0);
      const double nr = n.dot(r);
      if (nr < -1e-6) d.at<float>(v, u) = static_cast<float>(g.fx * g.baseline_m / (h / -nr));
    }
  return d;
}

TEST(StereoFloor, PlaneFromPoseGivesHeightsAboveTheFloor) {
  // The sim's mount: optical z along base x, x along -y, y along -z, 0.3 m up.
  const cv::Matx33d R_base_opt(0, 0, 1, -1, 0, 0, 0, -1, 0);
  auto plane = ms::ground_plane_from_pose(R_base_opt, cv::Vec3d(0.16, 0.05, 0.3));
  EXPECT_NEAR(plane.normal[1], -1.0, 1e-12);
  EXPECT_NEAR(plane.offset_m, 0.3, 1e-12);
  // Pitched down 0.3 rad about the optical x axis: points built in base_link, moved into the optical
  // frame, have their base_link z as height.
  const double p = 0.3;
  const cv::Matx33d Rx(1, 0, 0, 0, std::cos(p), -std::sin(p), 0, std::sin(p), std::cos(p));
  const cv::Matx33d R = R_base_opt * Rx;
  const cv::Vec3d t(0.1, 0.0, 0.45);
  plane = ms::ground_plane_from_pose(R, t);
  for (const cv::Vec3d& q_base : {cv::Vec3d(2, 0.5, 0), cv::Vec3d(1, -1, 0.5), cv::Vec3d(3, 0, 1.2)}) {
    const cv::Vec3d q_opt = R.t() * (q_base - t);
    EXPECT_NEAR(plane.height_m(q_opt), q_base[2], 1e-12);
  }
  EXPECT_THROW(ms::ground_plane_from_pose(cv::Matx33d(2, 0, 0, 0, 1, 0, 0, 0, 1), t), std::invalid_argument);
}

TEST(StereoFloor, FloorIsFreeAndABoxOnItIsAnObstacle) {
  const auto g = geometry();
  const double h = 0.3;
  for (double pitch : {0.0, 0.25}) {
    SCOPED_TRACE(pitch);
    cv::Mat d = floor_disparity(g, h, pitch);
    ms::AvoidanceParams ap;
    ap.threat_distance_m = 1.5;
    ms::AvoidanceGrid grid(g, ap);
    // Without floor removal the near floor fills the bottom row: a threat that is not there.
    auto r = grid.update(d);
    EXPECT_TRUE(r.threat);
    EXPECT_GT(r.occupancy[7], 0.5);
    // With it: nothing is an obstacle, the lower cells are seen (valid) and all floor.
    const cv::Vec3d n(0.0, -std::cos(pitch), -std::sin(pitch));
    grid.set_ground_plane(ms::GroundPlane{n, h});
    grid.reset();
    r = grid.update(d);
    EXPECT_FALSE(r.threat);
    for (int i : {6, 7, 8}) {
      EXPECT_GT(r.valid_fraction[i], 0.9) << i;
      EXPECT_LT(r.occupancy[i], 0.01) << i;
      EXPECT_GT(r.ground_fraction[i], 0.99) << i;
      EXPECT_TRUE(std::isinf(r.nearest_m[i])) << i;
    }
    // A box face 0.6 m ahead (fronto-parallel) standing on the floor in the bottom-middle cell: it
    // hides the floor behind it (nearest surface wins); the rows below its foot see the floor in
    // front. Expected occupancy from the closed form: box pixels higher than 5 cm over all valid ones.
    const cv::Rect c7 = ms::grid_cell(cv::Rect(0, 0, g.width, g.height), 7);
    const double box_z = 0.6;
    const float box_d = static_cast<float>(g.fx * g.baseline_m / box_z);
    long box_high = 0, valid = 0;
    for (int v = c7.y; v < c7.y + c7.height; ++v)
      for (int u = c7.x; u < c7.x + c7.width; ++u) {
        float& dv = d.at<float>(v, u);
        if (!(dv > box_d)) {  // floor farther than the box (or sky): the box is seen
          dv = box_d;
          const cv::Vec3d P = box_z * cv::Vec3d((u - g.cx) / g.fx, (v - g.cy) / g.fy, 1.0);
          box_high += n.dot(P) + h >= ap.min_obstacle_height_m;
        }
        ++valid;
      }
    ASSERT_GT(box_high, valid / 10);
    r = grid.update(d);
    const double expected = static_cast<double>(box_high) / valid;
    EXPECT_NEAR(r.occupancy[7], expected, 1e-6);
    EXPECT_EQ(r.threat, expected > ap.occupancy_threshold);  // level: 100 %; pitched: the foot hides ~85 %
    EXPECT_EQ(r.chosen_cell, 4);
    EXPECT_NEAR(r.nearest_m[7], box_z, 0.01);
    EXPECT_LT(r.occupancy[6], 0.01);
  }
}

TEST(StereoDebugImage, ColoursGridChosenCellAndInvalidPixels) {
  const auto g = geometry();
  const cv::Rect area(40, 8, 270, 225);                    // a valid ROI like the matcher's
  cv::Mat d(g.height, g.width, CV_32F, cv::Scalar(6.0f));  // far: 5 m
  const cv::Rect c0 = ms::grid_cell(area, 0), c4 = ms::grid_cell(area, 4), c8 = ms::grid_cell(area, 8);
  d(c4).setTo(40.0f);                                    // near: 0.75 m
  d(c0).setTo(std::numeric_limits<float>::quiet_NaN());  // no measurement
  d(c8).setTo(std::numeric_limits<float>::infinity());   // invalid too
  ms::AvoidanceParams ap;
  ms::AvoidanceGrid grid(g, ap);
  const auto r = grid.update(d, area);
  ASSERT_TRUE(r.threat);
  ASSERT_NE(r.chosen_cell, 4);
  const cv::Mat img = ms::draw_avoidance(d, r, 48.0f);
  ASSERT_EQ(img.type(), CV_8UC3);
  ASSERT_EQ(img.size(), d.size());
  auto px = [&](cv::Point p) { return img.at<cv::Vec3b>(p); };
  // Inside the cells, away from borders and the occupancy text at the top-left.
  auto inner = [](const cv::Rect& c) { return cv::Point(c.x + c.width * 3 / 4, c.y + c.height * 3 / 4); };
  EXPECT_EQ(px(inner(c0)), cv::Vec3b(0, 0, 0)) << "NaN is black";
  EXPECT_EQ(px(inner(c8)), cv::Vec3b(0, 0, 0)) << "inf is black";
  const cv::Vec3b near = px(inner(c4)), far = px(inner(ms::grid_cell(area, 3)));
  EXPECT_GT(near[2], near[0] + 100) << "near is warm (red)";
  EXPECT_GT(far[0], far[2] + 100) << "far is cool (blue)";
  // Outside the grid area the disparity is still drawn (no grid line there).
  EXPECT_EQ(px(cv::Point(10, 120)), far);
  // Grid lines: white on the left edge of cell 4 (not the chosen one), mid-height.
  EXPECT_EQ(px(cv::Point(c4.x, c4.y + c4.height / 2)), cv::Vec3b(255, 255, 255));
  // The chosen cell: outlined in red under threat; its centre marked white.
  const cv::Rect cc = r.cells[r.chosen_cell];
  EXPECT_EQ(px(cv::Point(cc.x + cc.width / 2, cc.y + 1)), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(px((cc.tl() + cc.br()) / 2), cv::Vec3b(255, 255, 255));
  // The text "100%" is written in cell 4 (white pixels near its top-left corner).
  const cv::Mat text_box = img(cv::Rect(c4.x + 4, c4.y + 4, 40, 14));
  cv::Mat white;
  cv::inRange(text_box, cv::Scalar(200, 200, 200), cv::Scalar(255, 255, 255), white);
  EXPECT_GT(cv::countNonZero(white), 10);
  // Without threat the outline is green.
  cv::Mat clear(g.height, g.width, CV_32F, cv::Scalar(6.0f));
  grid.reset();
  const auto rc = grid.update(clear, area);
  ASSERT_FALSE(rc.threat);
  const cv::Mat img2 = ms::draw_avoidance(clear, rc, 48.0f);
  const cv::Rect c = rc.cells[rc.chosen_cell];
  EXPECT_EQ(img2.at<cv::Vec3b>(c.y + 1, c.x + c.width / 2), cv::Vec3b(0, 255, 0));
  EXPECT_THROW(ms::draw_avoidance(cv::Mat(10, 10, CV_8U), rc, 48.0f), std::invalid_argument);
}

}  // namespace
