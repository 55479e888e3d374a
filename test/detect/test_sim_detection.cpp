// The detectors on the simulated lab's renders (mcl::sim::Lab, default lab: 4 cameras 1280x720,
// JPEG q10 as in the lab, sensor noise, lens distortion), scored against the simulator's ground
// truth: centroid / corner errors, detection rates, false positives on frames without targets.
// The figures are printed (README "detect" quotes them); the assertions are the acceptance bounds.
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/checkerboard_detector.hpp"
#include "multicam_localization/geometry/triangulation.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

using namespace mcl;

namespace {

// The shipped classes (config/blob_classes.yaml): the defaults are what is tested.
detect::BlobDetectorParams lab_blob_params() {
  detect::BlobDetectorParams p;
  p.classes = detect::read_colour_classes_file(std::string(MCL_SOURCE_DIR) + "/config/blob_classes.yaml");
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
    std::printf(
        "%-34s found %d/%d (%.1f%%), false positives %d, error px: mean %.3f rms %.3f median %.3f p95 %.3f max %.3f\n",
        what, found, expected, expected ? 100.0 * found / expected : 0.0, false_positives, mean, rms,
        e.empty() ? 0 : e[e.size() / 2], e.empty() ? 0 : e[std::min(e.size() - 1, e.size() * 95 / 100)],
        e.empty() ? 0 : e.back());
  }
  double mean() const {
    return errors.empty() ? 0 : std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size();
  }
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
  const sim::Lab lab(sim::LabParams::default_lab(), 7);
  const detect::BlobDetector full(lab_blob_params());
  auto half_params = lab_blob_params();
  half_params.half_resolution = true;
  const detect::BlobDetector half(half_params);
  Stats ref, ref_half, head, head_half;
  double sphere_bias_sum = 0, sphere_bias_max = 0, disc_bias_sum = 0, disc_bias_max = 0;
  int n_sphere = 0, n_disc = 0, frames = 0;
  for (int cam = 0; cam < lab.num_cameras(); ++cam) {
    const geometry::Transform T_camera_map = lab.T_map_camera(cam).inverse();
    for (double t : {0.0, 4.0, 9.0, 15.0, 22.0}) {
      const cv::Mat img = decode(lab.render_jpeg(cam, t));
      ++frames;
      std::vector<Eigen::Vector2d> ref_truth, head_truth;
      for (const auto& rp : lab.reference_points()) {
        const auto uv = lab.project(cam, rp.position_m);
        if (!uv || !lab.calibration(cam).pinhole().in_image(*uv, 15)) continue;
        const Eigen::Vector3d c = T_camera_map * rp.position_m, n = T_camera_map.linear() * Eigen::Vector3d::UnitZ();
        const Eigen::Vector2d offset = geometry::circle_centroid_offset_px(lab.calibration(cam).pinhole(), c, n,
                                                                           lab.config().reference_point_radius_m);
        ref_truth.push_back(*uv + offset);  // the disc's image centre (what a centroid measures)
        const double b = offset.norm();
        disc_bias_sum += b, disc_bias_max = std::max(disc_bias_max, b), ++n_disc;
      }
      if (lab.marker_visible(cam, t, 20)) {
        const Eigen::Vector3d m = lab.marker_position(t);
        const Eigen::Vector3d c = T_camera_map * m;
        const Eigen::Vector2d offset = geometry::sphere_centroid_offset_px(lab.calibration(cam).pinhole(), c,
                                                                           lab.config().robot.marker_radius_m());
        head_truth.push_back(*lab.project(cam, m) + offset);
        const double b = offset.norm();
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
  std::printf(
      "predicted ellipse-centre bias (|ellipse centre - projected centre|): floor discs mean %.3f max %.3f px "
      "(%d), head sphere mean %.3f max %.3f px (%d)\n",
      disc_bias_sum / std::max(1, n_disc), disc_bias_max, n_disc, sphere_bias_sum / std::max(1, n_sphere),
      sphere_bias_max, n_sphere);
  ASSERT_GT(ref.expected, 20);
  ASSERT_GT(head.expected, 5);
  EXPECT_GE(head.found, 0.95 * head.expected);
  EXPECT_LT(head.mean(), 0.5);
  EXPECT_LT(head.max(), 1.5);
  EXPECT_LT(head_half.mean(), 0.8);
  // The floor discs with the shipped classes: (nearly) all found, none invented (the brown boxes
  // and the floor's texture stay out). Their centroid error (mean ~0.9 px, up to ~3.8 px) is JPEG
  // q10's: a disc of 60-500 px^2 spans one or two 16x16 chroma blocks, and a block holding only a
  // sliver of the disc (next to its printed number) is quantized to the floor's grey, cutting the
  // disc at the block edge in both chroma and luma (on the raw renders: mean 0.09 px, apart from
  // a disc the robot partly hides).
  EXPECT_GE(ref.found, 0.95 * ref.expected);
  EXPECT_EQ(ref.false_positives, 0);
  EXPECT_LT(ref.mean(), 1.2);
  EXPECT_LT(ref.max(), 4.5);
  EXPECT_GE(ref_half.found, 0.9 * ref_half.expected);
  EXPECT_EQ(ref_half.false_positives, 0);
  // The head's extra detections (if any) come from frames where marker_visible() with its 20 px
  // margin says hidden: not counted as false positives here.
}

// The head is a shaded sphere (lit from above) and the streams are JPEG q10: a colour threshold
// places the boundary of the blurred edge where the blend of blob and background crosses it, so the
// dark side loses more pixels and the mask centroid moves towards the light by 0.2-0.6 px per
// camera (measured: flat shading or no JPEG gives < 0.05 px). The edge unmixing removes this.
TEST(SimDetection, HeadCentroidIsUnbiasedOnTheShadedSphereAtJpegQ10) {
  const sim::Lab lab(sim::LabParams::default_lab(), 1);
  auto params = lab_blob_params();
  const detect::BlobDetector refined(params);
  params.edge_refinement = false;
  const detect::BlobDetector mask(params);
  double worst_refined = 0, worst_mask = 0;
  for (int cam = 0; cam < lab.num_cameras(); ++cam) {
    const auto pinhole = lab.calibration(cam).pinhole();
    const geometry::Transform T_camera_map = lab.T_map_camera(cam).inverse();
    Eigen::Vector2d sum_refined = Eigen::Vector2d::Zero(), sum_mask = Eigen::Vector2d::Zero();
    int n = 0;
    for (int k = 0; k < 25; ++k) {
      const double t = 0.4 * k;
      if (!lab.marker_visible(cam, t, 20)) continue;
      const Eigen::Vector3d c = T_camera_map * lab.marker_position(t);
      const Eigen::Vector2d truth =
          *pinhole.project(c) + geometry::sphere_centroid_offset_px(pinhole, c, lab.config().robot.marker_radius_m());
      const cv::Mat img = decode(lab.render_jpeg(cam, t));
      auto nearest = [&](const detect::ObservationSet& set) -> std::optional<Eigen::Vector2d> {
        for (const auto& p : pixels_of(set, 1))
          if ((p - truth).norm() < 4) return p - truth;
        return std::nullopt;
      };
      const auto e_refined = nearest(refined.detect(img)), e_mask = nearest(mask.detect(img));
      if (!e_refined || !e_mask) continue;
      sum_refined += *e_refined, sum_mask += *e_mask, ++n;
    }
    ASSERT_GT(n, 5) << "camera " << cam;
    const Eigen::Vector2d b_refined = sum_refined / n, b_mask = sum_mask / n;
    std::printf("cam%d head bias over %d frames: mask centroid (%.3f, %.3f) px, edge refinement (%.3f, %.3f) px\n",
                cam + 1, n, b_mask.x(), b_mask.y(), b_refined.x(), b_refined.y());
    worst_refined = std::max(worst_refined, b_refined.norm());
    worst_mask = std::max(worst_mask, b_mask.norm());
  }
  EXPECT_GT(worst_mask, 0.25);     // the effect is there (else this test shows nothing)
  EXPECT_LT(worst_refined, 0.12);  // and the refinement removes it
}

TEST(SimDetection, NoFalsePositivesOnFramesWithoutTargets) {
  // The same lab without reference points, board and tags, the head recoloured to grey: nothing
  // of any class may be reported.
  auto config = sim::LabParams::default_lab();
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
  std::printf("sim frames without targets: %d frames, false positives: blobs %d, boards %d, tags %d\n", frames, blob_fp,
              board_fp, tag_fp);
  EXPECT_EQ(blob_fp, 0);  // the brown obstacle boxes (hue in the orange range) stay out
  EXPECT_EQ(board_fp, 0);
  EXPECT_EQ(tag_fp, 0);
}

TEST(SimDetection, CheckerboardCornersAndTags) {
  const sim::Lab lab(sim::LabParams::default_lab(), 5);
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
  // The sim's 10 cm-square board seen from 3-5 m is a 3:1 trapezoid whose squares the coarse quad
  // search on the 640-wide copy cannot assemble: the fast check passes it to the sector-based
  // fallback at full size (CheckerboardParams::sb_fallback), which finds it in every view.
  EXPECT_EQ(boards_found, boards_visible);
  EXPECT_LT(corners.mean(), 0.5);
  EXPECT_LT(corners.max(), 1.5);
  EXPECT_EQ(corners.false_positives, 0);
  EXPECT_EQ(tag_order_errors, 0);  // the corner order is libapriltag's, as the sim's truth
  EXPECT_LT(tag_corners.mean(), 0.6);
}
