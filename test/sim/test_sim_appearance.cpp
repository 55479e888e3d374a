// The appearance model puts each effect where its truth says: camera gains and white balance, the
// light step and the auto-exposure's lag, the marker's highlight, distractors and walkers of the
// marker's colour, occluders, rolling shutter. Measured on rendered pixels (noise off) against the
// model's closed forms and projections of the truth.
#include "multicam_localization/sim/appearance.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

namespace {

using mcl::sim::AppearancePreset;
using mcl::sim::Lab;
using mcl::sim::LabParams;

LabParams quiet(AppearancePreset preset) {
  LabParams cfg = LabParams::default_lab();
  cfg.render.noise_sigma = 0.0;
  cfg.set_appearance(preset);
  return cfg;
}

const Lab& clean_lab() {
  static const Lab lab(quiet(AppearancePreset::kClean), 3);
  return lab;
}
const Lab& lab_lab() {
  static const Lab lab(quiet(AppearancePreset::kLab), 3);
  return lab;
}
// The lab preset without its walkers: what the camera gains alone do to the static scene.
LabParams no_walkers() {
  LabParams cfg = quiet(AppearancePreset::kLab);
  cfg.appearance.walkers.clear();
  return cfg;
}
const Lab& lab_no_walkers() {
  static const Lab lab(no_walkers(), 3);
  return lab;
}

// Mask of pixels of the marker's hue (the robot's green: OpenCV hue 45..75, saturation >= 100).
cv::Mat marker_hue_mask(const cv::Mat& bgr) {
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(45, 100, 40), cv::Scalar(75, 255, 255), mask);
  return mask;
}

bool marker_hue_at(const cv::Mat& bgr, const Eigen::Vector2d& uv) {
  const cv::Mat mask = marker_hue_mask(bgr);
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  return u >= 0 && v >= 0 && u < mask.cols && v < mask.rows && mask.at<uint8_t>(v, u) != 0;
}

}  // namespace

TEST(SimAppearance, CleanPresetIsTheLabAsBefore) {
  LabParams plain = LabParams::default_lab();
  plain.render.noise_sigma = 0.0;
  const Lab before(plain, 3);
  for (double t : {0.0, 21.3}) {
    cv::Mat diff;
    cv::absdiff(before.render(1, t), clean_lab().render(1, t), diff);
    EXPECT_EQ(cv::norm(diff, cv::NORM_INF), 0.0) << "t " << t;
  }
  EXPECT_EQ(mcl::sim::appearance_preset_from_name("lab"), AppearancePreset::kLab);
  EXPECT_THROW(mcl::sim::appearance_preset_from_name("dusk"), std::invalid_argument);
  LabParams bad = LabParams::default_lab();
  bad.set_appearance(AppearancePreset::kLab);
  bad.appearance.rolling_shutter_readout_s = -0.01;
  EXPECT_THROW(Lab(bad, 1), std::invalid_argument);
}

TEST(SimAppearance, CameraGainAndWhiteBalanceScaleTheStaticScene) {
  const auto& a = lab_no_walkers().config().appearance;
  // Static pixels (away from everything that moves) at t = 2 s: lab = clean x the camera's gains.
  const double t = 2.0;
  std::vector<Eigen::Vector3d> gains;
  for (int cam = 0; cam < lab_no_walkers().num_cameras(); ++cam) {
    const Eigen::Vector3d g = mcl::sim::camera_gain_bgr(a, cam, t, lab_no_walkers().seed());
    gains.push_back(g);
    const cv::Mat clean = clean_lab().render(cam, t), lab = lab_no_walkers().render(cam, t);
    // Pixels the lab's objects do not cover: equal to clean within rounding, per channel ratio.
    Eigen::Vector3d sum_clean = Eigen::Vector3d::Zero(), sum_lab = Eigen::Vector3d::Zero();
    const cv::Mat& static_lab = lab_no_walkers().static_image(cam);
    const cv::Mat& static_clean = clean_lab().static_image(cam);
    int n = 0;
    for (int v = 0; v < clean.rows; v += 7)
      for (int u = 0; u < clean.cols; u += 7) {
        const cv::Vec3b c = clean.at<cv::Vec3b>(v, u), l = lab.at<cv::Vec3b>(v, u);
        // Same static scene here (no distractor), no robot or walker, no clipping.
        if (static_lab.at<cv::Vec3b>(v, u) != static_clean.at<cv::Vec3b>(v, u) || c != static_clean.at<cv::Vec3b>(v, u))
          continue;
        bool ok = true;
        for (int k = 0; k < 3; ++k) ok = ok && l[k] < 250 && c[k] > 30;
        if (!ok) continue;
        for (int k = 0; k < 3; ++k) sum_clean[k] += c[k], sum_lab[k] += l[k];
        ++n;
      }
    ASSERT_GT(n, 1000) << "camera " << cam;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(sum_lab[k] / sum_clean[k], g[k], 0.01) << "camera " << cam << " channel " << k;
  }
  // The cameras differ from each other, as real ones do (gain sd 0.12, white balance sd 0.06).
  double spread = 0;
  for (size_t i = 1; i < gains.size(); ++i) spread = std::max(spread, (gains[i] - gains[0]).cwiseAbs().maxCoeff());
  EXPECT_GT(spread, 0.03);
  // Auto-exposure drifts slowly: a few percent over tens of seconds, not frame to frame.
  const Eigen::Vector3d g0 = mcl::sim::camera_gain_bgr(a, 0, 2.0, 3), g1 = mcl::sim::camera_gain_bgr(a, 0, 2.1, 3);
  const Eigen::Vector3d g15 = mcl::sim::camera_gain_bgr(a, 0, 15.0, 3);
  EXPECT_LT((g1 - g0).cwiseAbs().maxCoeff() / g0[1], 0.005);
  EXPECT_GT((g15 - g0).cwiseAbs().maxCoeff() / g0[1], 0.005);
}

TEST(SimAppearance, LightStepDimsEveryCameraAndAutoExposureRecoversPartly) {
  const auto& a = lab_no_walkers().config().appearance;
  ASSERT_GT(a.light_step_s, 0);
  const double before = a.light_step_s - 0.05, after = a.light_step_s + 0.05,
               settled = a.light_step_s + 5 * a.ae_time_constant_s;
  for (int cam = 0; cam < lab_no_walkers().num_cameras(); ++cam) {
    // The mean of the static scene scales with the camera's gain, measured on the rendered frames.
    auto mean_green = [&](double t) { return cv::mean(lab_no_walkers().render(cam, t))[1]; };
    auto gain = [&](double t) { return mcl::sim::camera_gain_bgr(a, cam, t, 3)[1]; };
    const double step = mean_green(after) / mean_green(before);
    const double recovered = mean_green(settled) / mean_green(before);
    EXPECT_NEAR(step, gain(after) / gain(before), 0.02) << "camera " << cam;
    EXPECT_NEAR(recovered, gain(settled) / gain(before), 0.02) << "camera " << cam;
    // The step reaches the image at once (drift over 0.1 s: < 0.5 %) ...
    EXPECT_NEAR(step, a.light_step_factor, 0.01) << "camera " << cam;
    // ... and the auto-exposure takes back its share: factor^(1 - compensation), give or take
    // its drift (5 %) and the daylight ramp over 15 s.
    EXPECT_NEAR(recovered, std::pow(a.light_step_factor, 1 - a.ae_compensation), 0.1) << "camera " << cam;
    EXPECT_GT(recovered, step + 0.1);
  }
  EXPECT_DOUBLE_EQ(mcl::sim::light_level(a, 0.0), 1.0);
  EXPECT_NEAR(mcl::sim::light_level(a, 60.0) / mcl::sim::light_level(a, 30.0),
              (1 + 60 * a.daylight_ramp_per_s) / (1 + 30 * a.daylight_ramp_per_s), 1e-12);
}

TEST(SimAppearance, SpecularHighlightOnTheMarker) {
  // On the marker's disc (the clean render's marker-coloured pixels): the diffuse green ball has
  // blue and red under ~80 everywhere; the highlight lifts every channel somewhere on it.
  int checked = 0;
  for (double t : {3.0, 11.0}) {
    for (int cam = 0; cam < 4; ++cam) {
      if (!clean_lab().marker_visible(cam, t, 40) || !lab_no_walkers().marker_visible(cam, t, 40)) continue;
      const auto uv = clean_lab().project(cam, clean_lab().marker_position(t));
      ASSERT_TRUE(uv);
      const Eigen::Vector3d g = mcl::sim::camera_gain_bgr(lab_no_walkers().config().appearance, cam, t, 3);
      const cv::Mat clean = clean_lab().render(cam, t), lab = lab_no_walkers().render(cam, t);
      // The disc's inside (its anti-aliased rim blends with the background).
      cv::Mat mask;
      cv::erode(marker_hue_mask(clean), mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
      double clean_best = 0, lab_best = 0;
      for (int dv = -35; dv <= 35; ++dv)
        for (int du = -35; du <= 35; ++du) {
          const int u = static_cast<int>(uv->x()) + du, v = static_cast<int>(uv->y()) + dv;
          if (u < 0 || v < 0 || u >= mask.cols || v >= mask.rows || !mask.at<uint8_t>(v, u)) continue;
          const cv::Vec3b c = clean.at<cv::Vec3b>(v, u), l = lab.at<cv::Vec3b>(v, u);
          clean_best = std::max(clean_best, static_cast<double>(std::min({c[0], c[1], c[2]})));
          lab_best = std::max(lab_best, std::min({l[0] / g[0], l[1] / g[1], l[2] / g[2]}));
        }
      EXPECT_LT(clean_best, 80) << "camera " << cam << " t " << t;
      EXPECT_GT(lab_best, 120) << "camera " << cam << " t " << t;
      ++checked;
    }
  }
  EXPECT_GE(checked, 4);
}

TEST(SimAppearance, DistractorsAndTheWalkingPersonWearTheMarkersColourWhereTheTruthPutsThem) {
  const auto& a = lab_lab().config().appearance;
  ASSERT_FALSE(a.distractors.empty());
  ASSERT_FALSE(a.walkers.empty());
  int seen_static = 0, seen_person = 0;
  for (int cam = 0; cam < 4; ++cam) {
    const double t = 4.0;
    const cv::Mat img = lab_lab().render(cam, t);
    const cv::Mat clean = clean_lab().render(cam, t);
    for (const auto& d : a.distractors) {
      const double z = d.band_hi_m > d.band_lo_m ? (d.band_lo_m + d.band_hi_m) / 2 : d.height_m / 2;
      // The point of the cylinder's surface facing the camera.
      const Eigen::Vector3d cpos = lab_lab().T_map_camera(cam).translation();
      Eigen::Vector2d towards = Eigen::Vector2d(cpos.x(), cpos.y()) - d.centre_m;
      towards.normalize();
      const Eigen::Vector2d p = d.centre_m + 0.8 * d.radius_m * towards;
      const auto uv = lab_lab().project(cam, Eigen::Vector3d(p.x(), p.y(), z));
      if (!uv || uv->x() < 5 || uv->y() < 5 || uv->x() > 1274 || uv->y() > 714) continue;
      if (!(lab_lab().static_depth(cam).at<float>(static_cast<int>(uv->y()), static_cast<int>(uv->x())) + 0.05 >
            (lab_lab().T_map_camera(cam).inverse() * Eigen::Vector3d(p.x(), p.y(), z)).z()))
        continue;  // hidden behind something else
      EXPECT_TRUE(marker_hue_at(img, *uv)) << "camera " << cam;
      EXPECT_FALSE(marker_hue_at(clean, *uv)) << "camera " << cam;
      ++seen_static;
    }
    const auto& person = a.walkers[0];
    Eigen::Vector2d at;
    ASSERT_TRUE(person.position(t, at));
    const auto uv =
        lab_lab().project(cam, Eigen::Vector3d(at.x(), at.y(), (person.body.band_lo_m + person.body.band_hi_m) / 2));
    if (uv && uv->x() > 5 && uv->y() > 5 && uv->x() < 1274 && uv->y() < 714) {
      EXPECT_TRUE(marker_hue_at(img, *uv)) << "camera " << cam << ": the jacket where the truth puts the person";
      ++seen_person;
    }
  }
  EXPECT_GE(seen_static, 3);
  EXPECT_GE(seen_person, 2);
  // The person moves: 1 s later it stands 0.8 m further on (speed 0.8 m/s, away from its turns).
  Eigen::Vector2d p0, p1;
  a.walkers[0].position(2.0, p0);
  a.walkers[0].position(3.0, p1);
  EXPECT_NEAR((p1 - p0).norm(), a.walkers[0].speed_mps, 1e-9);
}

TEST(SimAppearance, OccludersBlockACameraForSeconds) {
  const Lab& lab = lab_lab();
  const auto& a = lab.config().appearance;
  int occluders = 0;
  for (const auto& w : a.walkers) {
    if (!w.occluder) continue;
    ++occluders;
    // Which camera it passes: the nearest to its path's middle.
    const Eigen::Vector2d mid = (w.from_m + w.to_m) / 2;
    int cam = 0;
    for (int c = 1; c < lab.num_cameras(); ++c) {
      const auto pc = lab.T_map_camera(c).translation(), pb = lab.T_map_camera(cam).translation();
      if ((Eigen::Vector2d(pc.x(), pc.y()) - mid).norm() < (Eigen::Vector2d(pb.x(), pb.y()) - mid).norm()) cam = c;
    }
    // Over its pass, the seconds during which the marker (visible without it) is hidden from that camera.
    const double length = (w.to_m - w.from_m).norm();
    double blocked_s = 0;
    int checked = 0;
    for (double t = w.start_s; t < w.start_s + length / w.speed_mps; t += 0.1) {
      if (!clean_lab().marker_visible(cam, t)) continue;
      if (!lab.marker_visible(cam, t)) {
        blocked_s += 0.1;
        // And the rendered frame agrees: no marker colour at the marker's projection.
        if (checked++ < 3) {
          const auto uv = lab.project(cam, lab.marker_position(t));
          EXPECT_FALSE(marker_hue_at(lab.render(cam, t), *uv)) << "t " << t;
        }
      }
    }
    EXPECT_GE(blocked_s, 1.0) << "camera " << cam;
    // Before its pass it blocks nothing.
    Eigen::Vector2d p;
    EXPECT_FALSE(w.position(w.start_s - 0.1, p));
  }
  EXPECT_EQ(occluders, 2);
}

TEST(SimAppearance, RollingShutterExposesEachRowAtItsOwnTime) {
  // The robot at 1 m/s, only the rolling shutter on: the marker's centroid sits where the truth at
  // its row's exposure time projects, not where the truth at the frame's stamp does.
  LabParams cfg = quiet(AppearancePreset::kClean);
  cfg.set_path_speed(1.0);
  LabParams rs = cfg;
  rs.appearance.preset = AppearancePreset::kLab;
  rs.appearance.rolling_shutter_readout_s = 0.030;
  const Lab lab(rs, 5);
  int checked = 0;
  double worst_row_time = 0, worst_stamp = 0, best_stamp = 1e9;
  for (double t : {2.0, 5.0, 9.0, 14.0, 18.0}) {
    for (int cam = 0; cam < lab.num_cameras(); ++cam) {
      if (!lab.marker_visible(cam, t, 30)) continue;
      const cv::Mat mask = marker_hue_mask(lab.render(cam, t));
      const auto at_stamp = lab.project(cam, lab.marker_position(t));
      // Only the marker's blob: the pixels near its projection.
      cv::Mat roi = cv::Mat::zeros(mask.size(), CV_8U);
      cv::circle(roi, cv::Point(static_cast<int>(at_stamp->x()), static_cast<int>(at_stamp->y())), 40, 255, -1);
      cv::bitwise_and(mask, roi, roi);
      const cv::Moments m = cv::moments(roi, true);
      if (m.m00 < 50) continue;
      const Eigen::Vector2d centroid(m.m10 / m.m00, m.m01 / m.m00);
      // The row time of the marker's centre (one fixed-point step from its row at the stamp).
      double tr = mcl::sim::row_exposure_time(lab.config().appearance, t, at_stamp->y(), 720);
      const auto at_row = lab.project(cam, lab.marker_position(tr));
      tr = mcl::sim::row_exposure_time(lab.config().appearance, t, at_row->y(), 720);
      const auto at_row2 = lab.project(cam, lab.marker_position(tr));
      worst_row_time = std::max(worst_row_time, (centroid - *at_row2).norm());
      worst_stamp = std::max(worst_stamp, (centroid - *at_stamp).norm());
      best_stamp = std::min(best_stamp, (centroid - *at_stamp).norm());
      ++checked;
    }
  }
  ASSERT_GE(checked, 4);
  std::printf(
      "rolling shutter at 1 m/s: centroid vs truth at the row's time: worst %.2f px; at the stamp: %.2f..%.2f px\n",
      worst_row_time, best_stamp, worst_stamp);
  EXPECT_LT(worst_row_time, 0.5);
  EXPECT_GT(worst_stamp, 1.0);
  EXPECT_GT(worst_stamp, 3 * worst_row_time);
}

// An ablation takes out one part and leaves the rest: without "person" the jacket is gone from the
// pixels where the truth puts it (and the occluders and the static distractors stay); unknown names
// are refused with the valid ones listed.
TEST(SimAppearance, PartsCanBeRemovedOneByOne) {
  LabParams cfg = quiet(AppearancePreset::kLab);
  const auto full = cfg.appearance;
  mcl::sim::remove_appearance_parts(cfg.appearance, {"person", "rolling-shutter"});
  ASSERT_EQ(cfg.appearance.walkers.size() + 1, full.walkers.size());
  for (const auto& w : cfg.appearance.walkers) EXPECT_TRUE(w.occluder);
  EXPECT_EQ(cfg.appearance.distractors.size(), full.distractors.size());
  EXPECT_EQ(cfg.appearance.rolling_shutter_readout_s, 0.0);
  EXPECT_EQ(cfg.appearance.specular, full.specular);
  EXPECT_EQ(cfg.appearance.light_step_s, full.light_step_s);
  const Lab without(cfg, 3);
  const auto& person = full.walkers[0];
  ASSERT_FALSE(person.occluder);
  Eigen::Vector2d at;
  ASSERT_TRUE(person.position(4.0, at));
  int checked = 0;
  for (int cam = 0; cam < 4; ++cam) {
    const auto uv =
        lab_lab().project(cam, Eigen::Vector3d(at.x(), at.y(), (person.body.band_lo_m + person.body.band_hi_m) / 2));
    if (!uv || uv->x() < 5 || uv->y() < 5 || uv->x() > 1274 || uv->y() > 714) continue;
    EXPECT_TRUE(marker_hue_at(lab_lab().render(cam, 4.0), *uv)) << "camera " << cam;
    EXPECT_FALSE(marker_hue_at(without.render(cam, 4.0), *uv)) << "camera " << cam;
    ++checked;
  }
  EXPECT_GE(checked, 2);
  for (const char* part : {"exposure", "light", "specular", "distractors", "occluders"}) {
    auto a = full;
    mcl::sim::remove_appearance_parts(a, {part});
    EXPECT_TRUE(a.validate().empty()) << part << ": " << a.validate();
  }
  auto a = full;
  mcl::sim::remove_appearance_parts(a, {"exposure", "light", "specular"});
  EXPECT_EQ(a.specular, 0.0);
  EXPECT_EQ(a.exposure_gain_sd, 0.0);
  EXPECT_EQ(mcl::sim::light_level(a, 30.0), 1.0);
  try {
    mcl::sim::remove_appearance_parts(a, {"jacket"});
    FAIL() << "an unknown part is accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'jacket'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("occluders"), std::string::npos) << e.what();
  }
}

// sim_lab.launch gives the blob detectors the lab preset's readout as a literal (roslaunch cannot
// ask the core); this ties the two, so changing the preset without the launch file fails here.
TEST(SimAppearance, SimLabLaunchGivesTheDetectorsTheLabPresetsReadout) {
  std::ifstream in(std::string(MCL_SOURCE_DIR) + "/launch/sim_lab.launch");
  ASSERT_TRUE(in.good());
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::regex arg(
      R"re(name="rolling_shutter_readout_s" default="\$\(eval ([0-9.]+) if appearance == 'lab' else 0\.0\)")re");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, arg)) << "sim_lab.launch's rolling_shutter_readout_s argument changed form";
  LabParams lab = LabParams::default_lab();
  lab.set_appearance(AppearancePreset::kLab);
  EXPECT_DOUBLE_EQ(std::stod(m[1].str()), lab.appearance.rolling_shutter_readout_s);
  lab.set_appearance(AppearancePreset::kClean);
  EXPECT_EQ(lab.appearance.rolling_shutter_readout_s, 0.0) << "the launch file's else branch";
}
