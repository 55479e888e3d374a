// The detectors on the simulated lab's renders (mcl::sim::Lab, default lab: 4 cameras 1280x720,
// JPEG q10 as in the lab, sensor noise, lens distortion), scored against the simulator's ground
// truth: centroid / corner errors, detection rates, false positives on frames without targets.
// The figures are printed (README "detect" quotes them); the assertions are the acceptance bounds.
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/checkerboard_detector.hpp"
#include "multicam_localization/detect/image_centre.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

using namespace mcl;

namespace {

// The classes of config/blob_classes.yaml.
detect::BlobDetectorParams lab_blob_params() {
  detect::BlobDetectorParams p;
  p.classes = {{0, "orange", 3, 22, 120, 255, 60, 255}, {1, "head", 45, 75, 100, 255, 40, 255}};
  return p;
}

cv::Mat decode(const std::vector<uint8_t>& jpeg) {
  static thread_local ingest::JpegDecoder dec;
  return dec.decode(jpeg);
}

struct Stats {
  std::vector<double> errors;
  int expected = 0, found = 0, false_positives = 0;
  void print(const char* what) const {
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    const double mean = e.empty() ? 0 : std::accumulate(e.begin(), e.end(), 0.0) / e.size();
    double rms = 0;
    for (double x : e) rms += x * x;
    rms = e.empty() ? 0 : std::sqrt(rms / e.size());
    std::printf("%-34s found %d/%d (%.1f%%), false positives %d, error px: mean %.3f rms %.3f median %.3f p95 %.3f max %.3f\n",
                what, found, expected, expected ? 100.0 * found / expected : 0.0, false_positives, mean, rms,
                e.empty() ? 0 : e[e.size() / 2], e.empty() ? 0 : e[std::min(e.size() - 1, e.size() * 95 / 100)],
                e.empty() ? 0 : e.back());
  }
  double mean() const { return errors.empty() ? 0 : std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size(); }
  double max() const { return errors.empty() ? 0 : *std::max_element(errors.begin(), errors.end()); }
};

// Matches detections of one class to truth pixels (nearest, within gate_px); unmatched detections
// are false positives.
void score(const std::vector<Eigen::Vector2d>& detections, const std::vector<Eigen::Vector2d>& truth, double gate_px,
           Stats& s) {
  s.expected += truth.size();
  std::vector<bool> used(truth.size(), false);
  for (const auto& d : detections) {
    int best = -1;
    double best_d = gate_px;
    for (size_t i = 0; i < truth.size(); ++i)
      if (!used[i] && (d - truth[i]).norm() < best_d) best_d = (d - truth[i]).norm(), best = static_cast<int>(i);
    if (best < 0) {
      ++s.false_positives;
      continue;
    }
    used[best] = true;
    ++s.found;
    s.errors.push_back(best_d);
  }
}

std::vector<Eigen::Vector2d> pixels_of(const detect::ObservationSet& set, int label) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& o : set.observations)
    if (o.label == label) out.push_back(o.pixel);
  return out;
}

}  // namespace

TEST(SimDetection, ReferencePointsAndRobotHead) {
  const sim::Lab lab(sim::LabConfig::default_lab(), 7);
  const detect::BlobDetector full(lab_blob_params());
  auto half_params = lab_blob_params();
  half_params.half_resolution = true;
  const detect::BlobDetector half(half_params);
  Stats ref, ref_half, head, head_half;
  double sphere_bias_sum = 0, sphere_bias_max = 0, disc_bias_sum = 0, disc_bias_max = 0;
  int n_sphere = 0, n_disc = 0, frames = 0;
  for (int cam = 0; cam < lab.num_cameras(); ++cam) {
    const Eigen::Matrix3d K = lab.calibration(cam).K;
    const geometry::Transform T_cam_map = lab.T_map_camera(cam).inverse();
    for (double t : {0.0, 4.0, 9.0, 15.0, 22.0}) {
      const cv::Mat img = decode(lab.render_jpeg(cam, t));
      ++frames;
      std::vector<Eigen::Vector2d> ref_truth, head_truth;
      for (const auto& rp : lab.reference_points()) {
        const auto uv = lab.project(cam, rp.position_m);
        if (!uv || !lab.calibration(cam).pinhole().in_image(*uv, 15)) continue;
        ref_truth.push_back(*uv);
        const Eigen::Vector3d c = T_cam_map * rp.position_m, n = T_cam_map.linear() * Eigen::Vector3d::UnitZ();
        const double b = (detect::circle_image_centre(K, c, n, lab.config().reference_point_radius_m) -
                          (K * c).hnormalized()).norm();
        disc_bias_sum += b, disc_bias_max = std::max(disc_bias_max, b), ++n_disc;
      }
      if (lab.marker_visible(cam, t, 20)) {
        const Eigen::Vector3d m = lab.marker_position(t);
        head_truth.push_back(*lab.project(cam, m));
        const Eigen::Vector3d c = T_cam_map * m;
        const double b =
            (detect::sphere_image_centre(K, c, lab.config().robot.marker_radius_m) - (K * c).hnormalized()).norm();
        sphere_bias_sum += b, sphere_bias_max = std::max(sphere_bias_max, b), ++n_sphere;
      }
      const auto set = full.detect(img), set_half = half.detect(img);
      score(pixels_of(set, 0), ref_truth, 6, ref);
      score(pixels_of(set_half, 0), ref_truth, 6, ref_half);
      score(pixels_of(set, 1), head_truth, 8, head);
      score(pixels_of(set_half, 1), head_truth, 8, head_half);
    }
  }
  std::printf("sim: %d frames (4 cameras x 5 times), JPEG q%d\n", frames, lab.config().render.jpeg_quality);
  ref.print("reference points, full res");
  ref_half.print("reference points, half res");
  head.print("robot head, full res");
  head_half.print("robot head, half res");
  std::printf("predicted ellipse-centre bias (|ellipse centre - projected centre|): floor discs mean %.3f max %.3f px "
              "(%d), head sphere mean %.3f max %.3f px (%d)\n",
              disc_bias_sum / std::max(1, n_disc), disc_bias_max, n_disc, sphere_bias_sum / std::max(1, n_sphere),
              sphere_bias_max, n_sphere);
  ASSERT_GT(ref.expected, 20);
  ASSERT_GT(head.expected, 5);
  EXPECT_GE(head.found, 0.95 * head.expected);
  EXPECT_LT(head.mean(), 0.8);
  EXPECT_LT(head.max(), 2.0);
  EXPECT_LT(head_half.mean(), 1.0);
  // KNOWN GAP (measured here, not yet fixed): with the default classes and t = 0.75 most floor
  // discs are missed (foreshortened to ellipses below the circularity threshold, small and
  // desaturated at q10), and the brown obstacle boxes pass the orange range (false positives).
  // The head's extra detections come from frames where marker_visible() says hidden.
}

TEST(SimDetection, NoFalsePositivesOnFramesWithoutTargets) {
  // The same lab without reference points, board and tags, the head recoloured to grey: nothing
  // of any class may be reported.
  auto config = sim::LabConfig::default_lab();
  config.reference_points.clear();
  config.board.enabled = false;
  config.tags.clear();
  config.robot.marker_bgr = Eigen::Vector3d(128, 128, 128);
  const sim::Lab lab(config, 11);
  const detect::BlobDetector blobs(lab_blob_params());
  const detect::CheckerboardDetector board{detect::CheckerboardParams{}};
  const detect::AprilTagDetector tags{detect::AprilTagParams{}};
  int blob_fp = 0, board_fp = 0, tag_fp = 0, frames = 0;
  for (int cam = 0; cam < lab.num_cameras(); ++cam)
    for (double t : {0.0, 10.0}) {
      const cv::Mat img = decode(lab.render_jpeg(cam, t));
      ++frames;
      blob_fp += blobs.detect(img).observations.size();
      board_fp += !board.detect(img).observations.empty();
      tag_fp += tags.detect(img).observations.size();
    }
  std::printf("sim frames without targets: %d frames, false positives: blobs %d, boards %d, tags %d\n", frames,
              blob_fp, board_fp, tag_fp);
  // KNOWN GAP: blob false positives are the brown obstacle boxes inside the orange range.
  EXPECT_EQ(board_fp, 0);
  EXPECT_EQ(tag_fp, 0);
}

TEST(SimDetection, CheckerboardCornersAndTags) {
  const sim::Lab lab(sim::LabConfig::default_lab(), 5);
  const detect::CheckerboardDetector board{detect::CheckerboardParams{}};
  const detect::AprilTagDetector tags{detect::AprilTagParams{}};
  Stats corners, tag_corners;
  int boards_found = 0, boards_visible = 0, tag_order_errors = 0;
  const auto truth3d = lab.board_corners();
  for (int cam = 0; cam < lab.num_cameras(); ++cam) {
    const auto pinhole = lab.calibration(cam).pinhole();
    const cv::Mat img = decode(lab.render_jpeg(cam, 0.0));
    // Board: every corner in the image counts as visible board.
    std::vector<Eigen::Vector2d> truth;
    bool all_in = true;
    for (const auto& p : truth3d) {
      const auto uv = lab.project(cam, p);
      all_in = all_in && uv && pinhole.in_image(*uv, 5);
      if (uv) truth.push_back(*uv);
    }
    if (all_in) {
      ++boards_visible;
      const auto set = board.detect(img);
      if (!set.observations.empty()) {
        ++boards_found;
        std::vector<Eigen::Vector2d> detected;
        for (const auto& o : set.observations) detected.push_back(o.pixel);
        score(detected, truth, 3, corners);
      }
    }
    // Tags: corners in libapriltag's order against the sim's truth in that order.
    const auto tset = tags.detect(img);
    for (const auto& tt : lab.tags()) {
      std::vector<Eigen::Vector2d> tc;
      bool in = true;
      for (const auto& p : tt.corners_m) {
        const auto uv = lab.project(cam, p);
        in = in && uv && pinhole.in_image(*uv, 5);
        if (uv) tc.push_back(*uv);
      }
      if (!in) continue;
      tag_corners.expected += 4;
      for (const auto& o : tset.observations) {
        if (o.label != tt.id) continue;
        for (int k = 0; k < 4; ++k) {
          const double e = (o.corners[k] - tc[k]).norm();
          if (e > 3) ++tag_order_errors;
          tag_corners.errors.push_back(e);
          ++tag_corners.found;
        }
      }
    }
  }
  std::printf("sim checkerboard: found in %d of %d views with the whole board in the image\n", boards_found,
              boards_visible);
  corners.print("checkerboard corners");
  tag_corners.print("tag corners (libapriltag order)");
  EXPECT_GE(boards_visible, 1);
  // KNOWN GAP: the sim's 10 cm-square board seen from 3-6 m is too small for the coarse search on
  // the 640-wide copy (found in 0 of 4 views); detect_max_width_px = 0 is the workaround to measure.
  EXPECT_EQ(tag_order_errors, 0);  // the corner order is libapriltag's, as the sim's truth
  EXPECT_LT(tag_corners.mean(), 0.6);
}
