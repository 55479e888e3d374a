// Colour classes learned from a region around the sim's marker (lab appearance) against the
// rendered truth, the classes file round trip, and the per-camera tracker: back within 1 s of a
// light step that the learned class alone does not survive, and bounded so that no input moves it
// onto another hue; and ColourFeedback, the tracker as a detector node runs it, driven by the
// gating layer's per-frame answers.
#include "multicam_localization/detect/colour_feedback.hpp"
#include "multicam_localization/detect/colour_model.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

namespace {

using mcl::detect::ColourClass;
using mcl::detect::ColourTracker;
namespace sim = mcl::sim;

// The lab appearance with a deep light step at 3 s (the ceiling lights off, 35 % left from the window, no
// auto-exposure to take any of it back), no walkers, no rolling shutter: the marker's truth is then
// one projection per frame.
sim::LabParams step_lab_params() {
  sim::LabParams cfg = sim::LabParams::default_lab();
  cfg.set_appearance(sim::AppearancePreset::kLab);
  cfg.appearance.walkers.clear();
  cfg.appearance.rolling_shutter_readout_s = 0.0;
  cfg.appearance.light_step_s = 3.0;
  cfg.appearance.light_step_factor = 0.35;
  cfg.appearance.ae_compensation = 0.0;
  return cfg;
}
const sim::Lab& step_lab() {
  static const sim::Lab lab(step_lab_params(), 4);
  return lab;
}

cv::Mat jpeg_frame(const sim::Lab& lab, int cam, double t) {
  const auto bytes = lab.render_jpeg(cam, t);
  return cv::imdecode(bytes, cv::IMREAD_COLOR);
}

// The camera that sees the marker best at t (nearest, unoccluded).
int best_camera(const sim::Lab& lab, double t) {
  int best = -1;
  double best_d = 1e9;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    if (!lab.marker_visible(c, t, 60)) continue;
    const double d = (lab.T_map_camera(c).translation() - lab.marker_position(t)).norm();
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

// The head class learned at 1 s (before the step) from an 81 px box around the marker in the camera
// that sees it best; an empty class when no camera sees it.
mcl::detect::LearnedColour learned_before_the_step(const sim::Lab& lab) {
  const int cam0 = best_camera(lab, 1.0);
  if (cam0 < 0) return {};
  const Eigen::Vector2d uv0 = *lab.project(cam0, lab.marker_position(1.0));
  return mcl::detect::learn_colour_class(
      jpeg_frame(lab, cam0, 1.0), cv::Rect(static_cast<int>(uv0.x()) - 40, static_cast<int>(uv0.y()) - 40, 81, 81), {},
      "head", 1);
}

}  // namespace

TEST(ColourModel, LearnsTheMarkerFromARoiAndRejectsTheRoom) {
  const sim::Lab& lab = step_lab();
  const double t = 1.0;
  const int cam = best_camera(lab, t);
  ASSERT_GE(cam, 0);
  const cv::Mat img = jpeg_frame(lab, cam, t);
  const Eigen::Vector2d uv = *lab.project(cam, lab.marker_position(t));
  const cv::Rect roi(static_cast<int>(uv.x()) - 40, static_cast<int>(uv.y()) - 40, 81, 81);
  // Negatives: the same camera's room without the robot (its static scene, with the camera's gain).
  cv::Mat room;
  lab.static_image(cam).copyTo(room);
  const auto learned = mcl::detect::learn_colour_class(img, roi, {room}, "head", 1);
  // Truth: the marker's disc (radius from the sphere's distance), its inner 70 % (the rim is
  // blended with the background by JPEG).
  const double dist = (lab.T_map_camera(cam).inverse() * lab.marker_position(t)).z();
  const double r_px = lab.calibration(cam).K(0, 0) * lab.config().robot.marker_radius_m() / dist;
  cv::Mat disc = cv::Mat::zeros(img.size(), CV_8U);
  cv::circle(disc, cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
             static_cast<int>(0.7 * r_px), 255, -1);
  cv::Mat hsv;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
  int inside = 0, kept = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      if (!disc.at<uint8_t>(y, x)) continue;
      ++inside;
      const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
      const auto& c = learned.colour;
      kept += p[0] >= c.hue_min && p[0] <= c.hue_max && p[1] >= c.sat_min && p[2] >= c.val_min;
    }
  std::printf("learned %d..%d s>=%d v>=%d from %zu px; marker disc kept %d of %d; room pixels passing %.5f %%\n",
              learned.colour.hue_min, learned.colour.hue_max, learned.colour.sat_min, learned.colour.val_min,
              learned.sample_pixels, kept, inside, 100 * learned.negative_fraction);
  ASSERT_GT(inside, 50);
  EXPECT_GT(kept, 0.85 * inside);
  // The room of the clean lab (no distractors) does not pass; the lab's room does where its
  // distractors wear the marker's colour, and the learner says so.
  sim::LabParams clean_cfg = sim::LabParams::default_lab();
  const sim::Lab clean(clean_cfg, 4);
  EXPECT_LT(mcl::detect::colour_fraction(clean.static_image(cam), learned.colour), 1e-5);
  EXPECT_FALSE(learned.warning.empty()) << "the lab's green bin and tube share the marker's colour";
  EXPECT_EQ(learned.colour.class_name, "head");
  EXPECT_EQ(learned.colour.label, 1);
  // Bad input: a clear error.
  EXPECT_THROW(mcl::detect::learn_colour_class(img, cv::Rect(1270, 700, 40, 40), {}, "x", 0), std::invalid_argument);
  EXPECT_THROW(mcl::detect::learn_colour_class(room, cv::Rect(10, 600, 40, 40), {}, "x", 0), std::invalid_argument)
      << "a ROI of grey floor holds no colour";
}

TEST(ColourModel, ClassesFileRoundTripIsAtomicWithBackup) {
  const auto dir = std::filesystem::temp_directory_path() / ("mcl_colour_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "blob_classes.yaml").string();
  std::vector<ColourClass> classes(2);
  classes[0] = {0, "orange", 3, 20, 180, 255, 180, 255, 0.4, 40};
  classes[1] = {1, "head", 170, 8, 100, 255, 40, 255};  // wraps through 0
  mcl::detect::write_colour_classes_file(path, classes);
  classes[1].val_min = 55;
  mcl::detect::write_colour_classes_file(path, classes);
  const auto back = mcl::detect::read_colour_classes_file(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].hue_min, 170);
  EXPECT_EQ(back[1].hue_max, 8);
  EXPECT_EQ(back[1].val_min, 55);
  EXPECT_DOUBLE_EQ(back[0].circularity_min, 0.4);
  EXPECT_EQ(mcl::detect::read_colour_classes_file(path + ".bak")[1].val_min, 40) << "the previous file is kept";
  std::filesystem::remove_all(dir);
}

TEST(ColourModel, TrackerRecoversWithinOneSecondOfALightStepTheLearnedClassDoesNotSurvive) {
  const sim::Lab& lab = step_lab();
  const auto& a = lab.config().appearance;
  const auto learned = learned_before_the_step(lab);
  ASSERT_FALSE(learned.colour.class_name.empty());
  mcl::detect::BlobDetectorParams bp;
  ColourTracker tracker(learned.colour);
  // 10 fps from 2 s to 5 s: a frame counts as found when a blob of the class lies within 3 px of
  // the marker's true projection (what the gating layer accepts); its pixels then update the tracker.
  double first_found_after_step = -1, fixed_found_after_step = 0;
  int fixed_frames_after = 0;
  for (double t = 2.0; t < 5.0; t += 0.1) {
    const int cam = best_camera(lab, t);
    if (cam < 0) continue;
    const cv::Mat img = jpeg_frame(lab, cam, t);
    const Eigen::Vector2d uv = *lab.project(cam, lab.marker_position(t));
    auto found_with = [&](const ColourClass& c) {
      bp.classes = {c};
      for (const auto& o : mcl::detect::BlobDetector(bp).detect(img).observations)
        if ((o.pixel - uv).norm() < 3.0) return true;
      return false;
    };
    const bool found = found_with(tracker.current());
    if (std::getenv("MCL_DEBUG_TRACKER")) {
      bp.classes = {tracker.current()};
      double nearest = 1e9;
      for (const auto& o : mcl::detect::BlobDetector(bp).detect(img).observations)
        nearest = std::min(nearest, (o.pixel - uv).norm());
      std::printf("t %.1f cam %d found %d v>=%d s>=%d nearest %.1f\n", t, cam, found, tracker.current().val_min,
                  tracker.current().sat_min, nearest);
    }
    if (found)
      tracker.accepted(mcl::detect::blob_pixels(img, tracker.current(),
                                                cv::Point(static_cast<int>(uv.x()), static_cast<int>(uv.y()))));
    else
      tracker.missed();
    if (t >= a.light_step_s) {
      if (found && first_found_after_step < 0) first_found_after_step = t - a.light_step_s;
      fixed_found_after_step += found_with(learned.colour);
      ++fixed_frames_after;
    } else {
      EXPECT_TRUE(found) << "t " << t << ": before the step the learned class finds the marker";
    }
  }
  std::printf(
      "light x%.2f at %.1f s: tracker back after %.1f s (val_min %d -> %d); learned class alone: %.0f of %d frames\n",
      a.light_step_factor, a.light_step_s, first_found_after_step, learned.colour.val_min, tracker.current().val_min,
      fixed_found_after_step, fixed_frames_after);
  EXPECT_LT(fixed_found_after_step, 0.2 * fixed_frames_after) << "the step must defeat the learned class";
  ASSERT_GE(first_found_after_step, 0.0);
  EXPECT_LE(first_found_after_step, 1.0);
}

// The node's loop at half resolution (blob_detector's default): the detector runs with the
// feedback's current class, remembers the frame, and the "gate" answers with the blob within 3 px
// of the marker's true projection (what the localizer accepts) or with none. No truth reaches the
// tracker except through that answer.
TEST(ColourFeedback, TheGatesAnswersBringTheClassBackWithinOneSecondOfALightStep) {
  const sim::Lab& lab = step_lab();
  const auto& a = lab.config().appearance;
  const auto learned = learned_before_the_step(lab);
  ASSERT_FALSE(learned.colour.class_name.empty());
  mcl::detect::ColourFeedback feedback(learned.colour);
  mcl::detect::BlobDetectorParams bp;
  bp.half_resolution = true;
  double first_found_after_step = -1;
  int changes = 0;
  for (double t = 2.0; t < 5.0; t += 0.1) {
    const int cam = best_camera(lab, t);
    if (cam < 0) continue;
    const cv::Mat full = jpeg_frame(lab, cam, t);
    cv::Mat half;
    cv::resize(full, half, cv::Size(full.cols / 2, full.rows / 2), 0, 0, cv::INTER_AREA);
    bp.classes = {feedback.current()};
    const auto found = mcl::detect::BlobDetector(bp).detect_reduced(half, 2, full.size());
    feedback.remember(t, half, 2, found);
    const Eigen::Vector2d uv = *lab.project(cam, lab.marker_position(t));
    std::optional<Eigen::Vector2d> accepted;
    for (const auto& o : found.observations)
      if ((o.pixel - uv).norm() < 3.0) accepted = o.pixel;
    changes += feedback.answer(t, accepted) ? 1 : 0;
    if (t < a.light_step_s)
      EXPECT_TRUE(accepted) << "t " << t << ": before the step the learned class finds the marker";
    else if (accepted && first_found_after_step < 0)
      first_found_after_step = t - a.light_step_s;
  }
  std::printf("feedback: back %.1f s after the light step; %d class changes; val_min %d -> %d; answers %lu/%lu/%lu\n",
              first_found_after_step, changes, learned.colour.val_min, feedback.current().val_min,
              static_cast<unsigned long>(feedback.counts().accepted),
              static_cast<unsigned long>(feedback.counts().missed),
              static_cast<unsigned long>(feedback.counts().unmatched));
  ASSERT_GE(first_found_after_step, 0.0);
  EXPECT_LE(first_found_after_step, 1.0);
  EXPECT_LT(feedback.current().val_min, learned.colour.val_min) << "the floor followed the darker room";
  EXPECT_EQ(feedback.counts().unmatched, 0u);
}

TEST(ColourFeedback, AnswersForFramesItDoesNotHoldChangeNothing) {
  ColourClass learned;
  learned.class_name = "head";
  learned.hue_min = 50, learned.hue_max = 70, learned.sat_min = 100, learned.val_min = 120;
  mcl::detect::ColourFeedback feedback(learned, {}, 2);
  cv::Mat image(100, 100, CV_8UC3, cv::Scalar(0, 200, 0));
  mcl::detect::ObservationSet found;
  mcl::detect::Observation o;
  o.class_name = "head";
  o.pixel = Eigen::Vector2d(50, 50);
  found.observations = {o};
  for (double t : {1.0, 2.0, 3.0}) feedback.remember(t, image, 1, found);
  // Frame 1.0 was forgotten (two kept); an unknown stamp; a pixel near no remembered blob.
  EXPECT_FALSE(feedback.answer(1.0, std::nullopt));
  EXPECT_FALSE(feedback.answer(2.5, std::nullopt));
  EXPECT_FALSE(feedback.answer(2.0, Eigen::Vector2d(10, 10)));
  EXPECT_EQ(feedback.counts().unmatched, 3u);
  EXPECT_EQ(feedback.current().val_min, learned.val_min);
  // Each frame takes one answer: the second for 3.0 finds nothing.
  feedback.answer(3.0, Eigen::Vector2d(50, 50));
  EXPECT_EQ(feedback.counts().accepted, 1u);
  EXPECT_FALSE(feedback.answer(3.0, Eigen::Vector2d(50, 50)));
  EXPECT_EQ(feedback.counts().unmatched, 4u);
  EXPECT_THROW(mcl::detect::ColourFeedback(learned, {}, 0), std::invalid_argument);
}

TEST(ColourModel, TrackerStaysWithinItsBoundsWhateverItIsFed) {
  ColourClass learned{1, "head", 55, 65, 120, 255, 80, 255};
  mcl::detect::ColourTrackerParams p;
  ColourTracker tracker(learned, p);
  // A distractor of a neighbouring hue (75: yellow-green), bright and saturated, fed as if accepted
  // a thousand times: the hue window moves at most max_hue_shift and never reaches it.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(75, 200, 220)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const std::vector<cv::Vec3b> distractor(200, bgr.at<cv::Vec3b>(0, 0));
  for (int i = 0; i < 1000; ++i) {
    tracker.accepted(distractor);
    EXPECT_LE(std::abs(tracker.current().hue_min - learned.hue_min), p.max_hue_shift);
    EXPECT_LE(std::abs(tracker.current().hue_max - learned.hue_max), p.max_hue_shift);
    EXPECT_LT(tracker.current().hue_max, 75);
    EXPECT_LE(tracker.current().val_min, learned.val_min * p.max_floor_factor + 0.5);
    EXPECT_LE(tracker.current().sat_min, learned.sat_min * p.max_floor_factor + 0.5);
  }
  // Endless misses lower the floors to their limit and no further.
  for (int i = 0; i < 1000; ++i) tracker.missed();
  EXPECT_EQ(tracker.current().val_min, static_cast<int>(std::lround(learned.val_min * p.min_floor_factor)));
  EXPECT_GE(tracker.current().sat_min, static_cast<int>(std::lround(learned.sat_min * p.min_sat_factor)));
  p.rate = 0;
  EXPECT_THROW(ColourTracker(learned, p), std::invalid_argument);
}
