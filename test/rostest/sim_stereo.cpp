// Gtest node for sim_stereo.test: drives /clock in lockstep with stereo_avoidance, then checks
// every avoidance result against the truth at its stamp: tf map <- truth/base_link (sim_lab's
// ground truth) composed with base_link <- stereo_left_optical, and a ray cast of the lab's walls and
// boxes (LabParams::default_lab(), the same config sim_lab runs) through the pixels of each grid
// cell. The truth per cell follows the Avoidance message's definitions: nearest obstacle depth with
// 1 % of the cell's pixels allowed nearer, occupancy = share nearer than the threat distance.
#include "multicam_localization/Avoidance.h"
#include "multicam_localization/sim/lab_params.hpp"
#include "multicam_localization/stereo/avoidance.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/Image.h>
#include <stereo_msgs/DisparityImage.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Ray (origin o, direction r in map) against the lab: returns the ray parameter of the nearest hit
// and whether it is an obstacle (wall or box) rather than floor.
struct Hit {
  double t = kInf;
  bool obstacle = false;
};

Hit cast(const mcl::sim::LabParams& cfg, const Eigen::Vector3d& o, const Eigen::Vector3d& r) {
  Hit best;
  const Eigen::Vector2d lo = cfg.floor_min_m, hi = cfg.floor_min_m + cfg.floor_size_m;
  if (r.z() < 0) {  // floor z = 0
    const double t = -o.z() / r.z();
    const Eigen::Vector3d p = o + t * r;
    if (p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y() && t < best.t) best = {t, false};
  }
  for (int axis = 0; axis < 2; ++axis) {  // walls on the floor's edges
    for (double plane : {lo[axis], hi[axis]}) {
      if (std::abs(r[axis]) < 1e-12) continue;
      const double t = (plane - o[axis]) / r[axis];
      if (t <= 0) continue;
      const Eigen::Vector3d p = o + t * r;
      if (p.z() >= 0 && p.z() <= cfg.wall_height_m && t < best.t) best = {t, true};
    }
  }
  for (const auto& b : cfg.obstacles) {  // slab test in the box frame
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d ob = R * (o - Eigen::Vector3d(b.centre_m.x(), b.centre_m.y(), 0.0)), rb = R * r;
    const Eigen::Vector3d bl(-b.size_m.x() / 2, -b.size_m.y() / 2, 0.0),
        bh(b.size_m.x() / 2, b.size_m.y() / 2, b.size_m.z());
    double t0 = 0, t1 = kInf;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(rb[k]) < 1e-12) {
        if (ob[k] < bl[k] || ob[k] > bh[k]) t0 = kInf;
        continue;
      }
      double a = (bl[k] - ob[k]) / rb[k], c = (bh[k] - ob[k]) / rb[k];
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a);
      t1 = std::min(t1, c);
    }
    if (t0 <= t1 && t0 < best.t) best = {t0, true};
  }
  return best;
}

struct CellTruth {
  double nearest_m = kInf;  // robust, as the message defines it
  double occupancy = 0;
  int nearest_width_px = 0;  // columns of the cell with an obstacle within 0.2 m of nearest_m
};

// Truth for the nine cells of `area` seen from T_map_opt (optical ray directions have z = 1, so the
// ray parameter is the depth). Every `step`-th pixel in both directions.
std::array<CellTruth, 9> cell_truth(const mcl::sim::LabParams& cfg, const Eigen::Isometry3d& T_map_opt, double fx,
                                    double cx, double cy, const cv::Rect& area, double threat_m, int step) {
  std::array<CellTruth, 9> out;
  for (int i = 0; i < 9; ++i) {
    const cv::Rect c = mcl::stereo::grid_cell(area, i);
    std::vector<double> obstacle_depths;
    std::vector<std::pair<double, int>> depth_column;
    long hits = 0, near = 0;
    for (int v = c.y; v < c.y + c.height; v += step)
      for (int u = c.x; u < c.x + c.width; u += step) {
        const Eigen::Vector3d r = T_map_opt.linear() * Eigen::Vector3d((u - cx) / fx, (v - cy) / fx, 1.0);
        const Hit h = cast(cfg, T_map_opt.translation(), r);
        if (!std::isfinite(h.t)) continue;
        ++hits;
        if (!h.obstacle) continue;
        obstacle_depths.push_back(h.t);
        depth_column.emplace_back(h.t, u);
        near += h.t < threat_m;
      }
    std::sort(obstacle_depths.begin(), obstacle_depths.end());
    const size_t allowed = static_cast<size_t>(0.01 * hits);
    if (obstacle_depths.size() > allowed) {
      out[i].nearest_m = obstacle_depths[allowed];
      std::vector<int> columns;
      for (const auto& [z, u] : depth_column)
        if (z <= out[i].nearest_m + 0.2) columns.push_back(u);
      std::sort(columns.begin(), columns.end());
      out[i].nearest_width_px = static_cast<int>(std::unique(columns.begin(), columns.end()) - columns.begin()) * step;
    }
    out[i].occupancy = hits ? static_cast<double>(near) / hits : 0.0;
  }
  return out;
}

TEST(SimStereo, AvoidanceReactsToTheBoxesAsTheTruthSays) {
  ros::NodeHandle nh, pnh("~");
  const double threat_m = pnh.param("threat_distance_m", 1.5);
  const double sim_duration_s = pnh.param("sim_duration_s", 18.0);
  tf2_ros::Buffer tf(ros::Duration(120.0));
  tf2_ros::TransformListener listener(tf, nh);
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  std::vector<multicam_localization::Avoidance> results;
  stereo_msgs::DisparityImageConstPtr disparity;
  sensor_msgs::ImageConstPtr debug;
  auto s1 = nh.subscribe<multicam_localization::Avoidance>("/stereo/avoidance", 100,
                                                           [&](const auto& m) { results.push_back(*m); });
  auto s2 = nh.subscribe<stereo_msgs::DisparityImage>("/stereo/disparity", 2, [&](const auto& m) { disparity = m; });
  auto s3 = nh.subscribe<sensor_msgs::Image>("/stereo/debug_image", 2, [&](const auto& m) { debug = m; });

  double now = 1000.0;
  auto tick = [&](double advance_s) {
    now += advance_s;
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(now);
    clock.publish(c);
    ros::spinOnce();
    ros::WallDuration(0.01).sleep();
  };
  // Start-up: a slow clock (0.05x real time) until the first avoidance result.
  const ros::WallTime startup_deadline = ros::WallTime::now() + ros::WallDuration(90.0);
  while (results.empty() && ros::WallTime::now() < startup_deadline) tick(0.0005);
  ASSERT_FALSE(results.empty())
      << "no avoidance result within 90 s (sim_lab -> stereo/*/image_raw -> stereo_avoidance)";
  const double first = results.front().header.stamp.toSec();
  // Lockstep: 0.01 s of sim time per step, held while the results lag by more than 2 frames (10 Hz).
  ros::WallTime last_progress = ros::WallTime::now();
  size_t last_count = results.size();
  while (now < first + sim_duration_s) {
    const bool lagging = (now - first) * 10.0 > static_cast<double>(results.size()) + 2.0;
    tick(lagging ? 0.0 : 0.01);
    if (results.size() != last_count) {
      last_count = results.size();
      last_progress = ros::WallTime::now();
    }
    ASSERT_LT((ros::WallTime::now() - last_progress).toSec(), 30.0)
        << "stereo_avoidance stopped answering at sim time " << now;
  }
  for (int i = 0; i < 50; ++i) tick(0.01);  // tf after the last stamp, for interpolation
  ASSERT_GE(results.size(), static_cast<size_t>(sim_duration_s * 10.0 * 0.8));
  ASSERT_TRUE(disparity);
  ASSERT_TRUE(debug) << "debug_image is published while subscribed";
  EXPECT_EQ(debug->width, 640u);
  EXPECT_EQ(debug->height, 480u);
  EXPECT_EQ(debug->encoding, "bgr8");

  // The mount from tf: REP-103 optical frame (z forward = base x, x right = base -y, y down = base -z).
  const Eigen::Isometry3d T_base_opt =
      tf2::transformToEigen(tf.lookupTransform("base_link", "stereo_left_optical", ros::Time(0)));
  EXPECT_NEAR((T_base_opt.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-9);
  EXPECT_NEAR((T_base_opt.linear() * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-9);
  const Eigen::Isometry3d T_left_right =
      tf2::transformToEigen(tf.lookupTransform("stereo_left_optical", "stereo_right_optical", ros::Time(0)));
  EXPECT_NEAR((T_left_right.translation() - Eigen::Vector3d(0.10, 0, 0)).norm(), 0.0, 1e-9)
      << "10 cm baseline along +x";
  EXPECT_FLOAT_EQ(disparity->T, 0.10f);

  const auto cfg = mcl::sim::LabParams::default_lab();
  const double fx = disparity->f, cx = (cfg.stereo.width - 1) / 2.0, cy = (cfg.stereo.height - 1) / 2.0;
  const auto& w = disparity->valid_window;
  const cv::Rect area(static_cast<int>(w.x_offset), static_cast<int>(w.y_offset), static_cast<int>(w.width),
                      static_cast<int>(w.height));

  std::vector<double> depth_errors_px;  // |measured - truth| nearest depth as disparity error
  int threat_frames = 0, threat_hits = 0, free_frames = 0, free_hits = 0, choice_frames = 0, choice_good = 0,
      far_cells = 0, far_cells_clear = 0;
  double worst_near_error_m = 0;
  std::string worst;
  std::vector<double> near_errors_m;     // cells with an obstacle within the threat distance
  std::vector<double> occupancy_errors;  // |measured - truth| occupancy, every seen cell
  size_t no_truth = 0;
  for (const auto& m : results) {
    Eigen::Isometry3d T_map_base;
    try {
      T_map_base = tf2::transformToEigen(tf.lookupTransform("map", "truth/base_link", m.header.stamp));
    } catch (const std::exception& e) {
      ++no_truth;  // the first frames may precede the first truth tick
      continue;
    }
    const auto truth = cell_truth(cfg, T_map_base * T_base_opt, fx, cx, cy, area, threat_m, 4);
    bool truth_threat = false, truth_clear = true;
    double least = 1.0;
    for (int i = 0; i < 9; ++i) {
      truth_threat |= truth[i].occupancy > 0.35;  // clearly over the 0.2 threshold
      truth_clear &= truth[i].nearest_m > threat_m + 0.3 && truth[i].occupancy == 0.0;
      least = std::min(least, truth[i].occupancy);
      if (m.valid_fraction[i] < 0.5) continue;
      occupancy_errors.push_back(std::abs(m.occupancy[i] - truth[i].occupancy));
      // The nearest obstacle must be at least 32 px wide in the cell: the matcher loses narrower
      // slivers (the shaded side of a box ~15 px wide at the image edge as it leaves the view reads
      // as the wall behind; its occupancy stays right, ~3 %, and is checked below).
      if (truth[i].nearest_m < 3.0 && truth[i].nearest_width_px >= 32) {
        // Compare in disparity, where stereo's error is uniform: d = f * B / Z.
        const double e_px = std::abs(fx * 0.10 / m.nearest_m[i] - fx * 0.10 / truth[i].nearest_m);
        depth_errors_px.push_back(e_px);
        const double e_m = std::abs(m.nearest_m[i] - truth[i].nearest_m);
        if (truth[i].nearest_m < threat_m) near_errors_m.push_back(e_m);
        if (truth[i].nearest_m < threat_m && e_m > worst_near_error_m) {
          worst_near_error_m = e_m;
          worst = "t " + std::to_string(m.header.stamp.toSec() - first) + " s cell " + std::to_string(i) +
                  ": measured " + std::to_string(m.nearest_m[i]) + " m, truth " + std::to_string(truth[i].nearest_m) +
                  " m";
        }
      }
      if (truth[i].nearest_m > threat_m + 0.3) {
        ++far_cells;
        far_cells_clear += m.occupancy[i] < 0.05f;
      }
    }
    if (truth_threat) {
      ++threat_frames;
      threat_hits += m.threat;
      ++choice_frames;
      choice_good += truth[m.chosen_cell].occupancy <= least + 0.1;
    }
    if (truth_clear) {
      ++free_frames;
      free_hits += !m.threat;
    }
  }
  ASSERT_GT(depth_errors_px.size(), 100u);
  std::sort(depth_errors_px.begin(), depth_errors_px.end());
  const double median_px = depth_errors_px[depth_errors_px.size() / 2],
               p90_px = depth_errors_px[depth_errors_px.size() * 9 / 10];
  std::sort(near_errors_m.begin(), near_errors_m.end());
  const double near_p90_m = near_errors_m.empty() ? 0 : near_errors_m[near_errors_m.size() * 9 / 10];
  std::sort(occupancy_errors.begin(), occupancy_errors.end());
  const double occ_p90 = occupancy_errors[occupancy_errors.size() * 9 / 10], occ_max = occupancy_errors.back();
  char summary[760];
  std::snprintf(summary, sizeof(summary),
                "sim stereo vs truth: %zu frames, %zu cells: nearest-obstacle error median %.2f px, 90%% %.2f px; "
                "within threat: %zu cells, 90%% %.3f m, worst %.3f m (%s); threat %d/%d, free %d/%d, choice %d/%d, far "
                "cells clear %d/%d; occupancy error 90%% %.3f max %.3f",
                results.size(), depth_errors_px.size(), median_px, p90_px, near_errors_m.size(), near_p90_m,
                worst_near_error_m, worst.c_str(), threat_hits, threat_frames, free_hits, free_frames, choice_good,
                choice_frames, far_cells_clear, far_cells, occ_p90, occ_max);
  RecordProperty("summary", summary);
  SCOPED_TRACE(summary);
  EXPECT_LE(no_truth, 3u) << "results without a truth pose";
  // The box ahead on the first straight comes within the threat distance; later nothing is near.
  ASSERT_GE(threat_frames, 5) << "the run must include the box ahead within " << threat_m << " m";
  ASSERT_GE(free_frames, 20) << "the run must include frames with nothing near";
  EXPECT_GE(threat_hits, threat_frames * 9 / 10)
      << threat_hits << " of " << threat_frames << " frames with the box near";
  EXPECT_GE(free_hits, free_frames * 95 / 100) << free_hits << " of " << free_frames << " free frames";
  EXPECT_GE(choice_good, choice_frames * 9 / 10) << "the chosen cell is one of the freest by the truth";
  EXPECT_GE(far_cells_clear, far_cells * 95 / 100) << "cells with nothing near read free";
  // Bounds from this test's measurements (see the summary it records) with margin; stereo's depth
  // error for a disparity error e is Z^2 e / (f B): 2 cm at 1.5 m for 0.5 px.
  EXPECT_LT(median_px, 0.5);
  EXPECT_LT(p90_px, 2.0);  // measured 0.8-1.3 px over runs
  ASSERT_GE(near_errors_m.size(), 50u);
  EXPECT_LT(near_p90_m, 0.05);
  EXPECT_LT(worst_near_error_m, 0.15);
  EXPECT_LT(occ_p90, 0.05);
  EXPECT_LT(occ_max, 0.25);  // measured up to 0.17 (a box edge entering a cell)
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_stereo_test");
  return RUN_ALL_TESTS();
}
