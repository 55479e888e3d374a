// mcloc evaluate on the simulated default lab (render -> JPEG q10 -> decode -> blob -> triangulate):
// the keys users script against, and errors that hold against the simulator's ground truth.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <future>
#include <iostream>
#include <map>
#include <string>

#include "../common/run_mcloc.hpp"

TEST(McLocEvaluate, FewFramesAgainstTruthAndBound) {
  // The clean appearance: this checks the estimator against the bound, not the detector against
  // distractors (evaluate's default, the lab appearance, is measured in docs/lab-appearance.md).
  const auto [exit_code, out] =
      run_mcloc("evaluate --timing synchronized --appearance clean --frames 6 --seed 3 --json");
  ASSERT_EQ(exit_code, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("frames"), 6);
  EXPECT_EQ(j.at("fixes"), 6);  // the default loop keeps the marker in >= 2 cameras
  const double rms = j.at("rms_m"), crlb = j.at("crlb_rms_m"), ratio = j.at("ratio");
  EXPECT_GT(crlb, 1e-4);
  EXPECT_GE(ratio, 0.7);  // no estimator beats the bound by much (6 frames: sampling slack)
  EXPECT_LT(ratio, 2.5);
  EXPECT_NEAR(ratio, rms / crlb, 1e-9);
  EXPECT_LE(j.at("max_m").get<double>(), 0.01);
  EXPECT_GT(j.at("us_per_fix").get<double>(), 0);
  for (const char* key : {"all_cameras_dlt_rms_m", "best_predicted_pair_rms_m", "subset_choice_rms_m"})
    EXPECT_LT(j.at("comparison").at(key).get<double>(), 0.01) << key;
  EXPECT_EQ(j.at("comparison").at("pairs_dlt").size(), 6u);  // 4 cameras
  EXPECT_GT(j.at("sphere_correction").at("offset_rms_px").get<double>(), 0.0);
  // With the blob detector's edge unmixing the marker centroids are unbiased (0.2-0.6 px towards
  // the light per camera before, 1.9 mm RMS): 0.55 mm here, 0.60 mm over 100 frames. The per-camera
  // bias itself is asserted by test_detect (SimDetection.HeadCentroidIsUnbiasedOnTheShadedSphereAtJpegQ10);
  // 6 frames are too few for it. (The target is 5 mm at ~4 m range.)
  EXPECT_LT(rms, 0.0012);
}

namespace {

struct OffsetErrors {
  double shared_ms = 0.0, worst_ms = 0.0;
};

OffsetErrors offset_errors(const nlohmann::json& j) {
  OffsetErrors e;
  const auto& cams = j.at("cameras");
  for (const auto& c : cams) {
    const double err = c.at("time_offset_ms").get<double>() - c.at("time_offset_truth_ms").get<double>();
    e.shared_ms += err / static_cast<double>(cams.size());
    e.worst_ms = std::max(e.worst_ms, std::abs(err));
  }
  return e;
}

}  // namespace

// Free-running cameras at the demo's 0.16 m/s, the localizer started from the cameras (no
// operator pose) with the rig make demo's start-up calibration found (test/data, a few mm off the
// sim's truth), against the sim's ground truth. The start's position error must not end up in the
// offset all cameras share: with the offsets held for the first seconds (the default),
// every offset ends within 15 ms of its truth and fusion beats the fixes. Without the hold the
// offsets used to end 50-85 ms off, all to the same side (the yaw then came from two fixes, and its
// error went into them). Since the yaw is fitted to every start fix, no hold is a milder loss and
// not on every seed: here (seed 1) 1.2 ms shared and 2.0 mm against 7.1 ms and 2.8 mm held, on
// seeds 2 and 3 7.9 and 12.7 ms against -1.3 and 3.9 ms (docs/time-sync.md). Both are printed.
TEST(McLocEvaluate, FreeRunningStartFromCalibratedCamerasKeepsTheSharedOffset) {
  const std::string common =
      "evaluate --fusion --timing free-running --appearance clean --speed-mps 0.16 "
      "--frames 450 --start-from-cameras --camera-poses " MCL_SOURCE_DIR
      "/test/data/sim_lab_calibrated_rig.yaml --json";
  // The two runs are independent processes: run them side by side.
  auto free_run = std::async(std::launch::async, [&common] { return run_mcloc(common + " --time-offset-hold-s 0"); });
  const auto [held_code, held_out] = run_mcloc(common);
  const auto [free_code, free_out] = free_run.get();
  ASSERT_EQ(held_code, 0) << held_out;
  const auto held = nlohmann::json::parse(held_out);
  ASSERT_EQ(free_code, 0) << free_out;
  const auto free = nlohmann::json::parse(free_out);
  EXPECT_EQ(held.at("filter_time_offset_hold_s").get<double>(), 5.0);
  EXPECT_EQ(free.at("filter_time_offset_hold_s").get<double>(), 0.0);
  const OffsetErrors h = offset_errors(held), f = offset_errors(free);
  const double held_rms = held.at("fused_rms_m"), free_rms = free.at("fused_rms_m");
  std::cout << "held: fused " << held_rms * 1000 << " mm, shared offset " << h.shared_ms << " ms off (worst "
            << h.worst_ms << "); not held: " << free_rms * 1000 << " mm, " << f.shared_ms << " ms (worst " << f.worst_ms
            << "); vision " << held.at("vision_rms_m").get<double>() * 1000 << " mm" << std::endl;
  EXPECT_LT(h.worst_ms, 15.0);
  EXPECT_LT(std::abs(h.shared_ms), 12.0);
  EXPECT_LT(held_rms, 0.005);
  EXPECT_LT(held_rms, 0.6 * held.at("vision_rms_m").get<double>());
  // Without the hold nothing runs away any more (it did: 50-85 ms).
  EXPECT_LT(std::abs(f.shared_ms), 15.0);
  EXPECT_LT(free_rms, 0.005);
}

// A warm start (--time-offsets, the localizer's ~time_offsets_file) from the true offsets and
// jitter: the offsets stay at the truth from the first view, and the 10 s run fuses better than the
// same run started cold. Seed 7 also has cameras whose clocks run ~24 ms behind, so their first
// frames are stamped before t = 0 (evaluate used to stop there: "robot: time must be >= 0").
TEST(McLocEvaluate, WarmStartFromSavedOffsets) {
  const std::string common =
      "evaluate --fusion --timing free-running --appearance clean --frames 100 --seed 7 --start-from-cameras --json";
  const auto [cold_code, cold_out] = run_mcloc(common);
  ASSERT_EQ(cold_code, 0) << cold_out;
  const auto cold = nlohmann::json::parse(cold_out);
  // The truth, from the simulator's timing: a camera's clock offset, or the receipt latency.
  const std::string file = ::testing::TempDir() + "mcloc_evaluate_warm_offsets.yaml";
  std::map<std::string, double> truth_ms;
  bool stamped_before_zero = false;
  {
    std::ofstream out(file);
    out << "cameras:\n";
    for (const auto& c : cold.at("cameras")) {
      const auto& t = c.at("timing");
      const bool stamped = t.at("sends_timestamp").get<bool>();
      const double offset_s = stamped ? t.at("stamp_offset_s").get<double>() : t.at("latency_mean_s").get<double>();
      stamped_before_zero |= stamped && offset_s + t.at("phase_s").get<double>() < 0.0;
      truth_ms[c.at("name")] = offset_s * 1e3;
      out << "  " << c.at("name").get<std::string>() << ": {time_offset_s: " << offset_s
          << ", std_s: 0.001, jitter_s: " << (stamped ? 0.0 : t.at("latency_jitter_s").get<double>()) << "}\n";
    }
  }
  EXPECT_TRUE(stamped_before_zero) << "seed 7 no longer has a frame stamped before t = 0";
  const auto [warm_code, warm_out] = run_mcloc(common + " --time-offsets " + file);
  ASSERT_EQ(warm_code, 0) << warm_out;
  const auto warm = nlohmann::json::parse(warm_out);
  for (const auto& c : warm.at("cameras")) {
    EXPECT_NEAR(c.at("time_offset_ms").get<double>(), truth_ms.at(c.at("name")), 3.0) << c.at("name");
    EXPECT_LT(c.at("time_offset_std_ms").get<double>(), 2.0) << c.at("name");
  }
  const double warm_rms = warm.at("fused_rms_m"), cold_rms = cold.at("fused_rms_m");
  std::cout << "10 s from the cameras: cold " << cold_rms * 1e3 << " mm, warm " << warm_rms * 1e3 << " mm" << std::endl;
  EXPECT_LT(warm_rms, 0.7 * cold_rms);
  // A file that is not there: a usage error naming it, no run.
  const auto [bad_code, bad_out] = run_mcloc(common + " --time-offsets /nonexistent/offsets.yaml", McLocStderr::kMerge);
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad_out.find("/nonexistent/offsets.yaml"), std::string::npos) << bad_out;
}

// The lab appearance's light step (x0.6 at 20 s, the auto-exposure taking 70 % of it back within
// ~3 s) in a run from 18 to 23 s. evaluate's detector keeps its fixed classes (the nodes' tracked
// class, blob_detector ~track_class, is tested in test_detect): over all cameras it finds the marker
// in more of the frames that show it (truth) in the second second after the step than in the first,
// and the fused track rides through: its RMS over the second after the step stays within twice the
// run's. Without the light part of the appearance there is no step to report.
TEST(McLocEvaluate, TheFusedTrackRidesThroughTheLightStep) {
  const std::string common = "evaluate --fusion --timing free-running --start-s 18 --frames 50 --json";
  const auto [code, out] = run_mcloc(common);
  ASSERT_EQ(code, 0) << out;
  const auto j = nlohmann::json::parse(out);
  ASSERT_TRUE(j.at("light_step").is_object()) << j.dump();
  const auto& step = j.at("light_step");
  EXPECT_EQ(step.at("at_s").get<double>(), 20.0);
  EXPECT_EQ(step.at("factor").get<double>(), 0.6);
  int first = 0, second = 0, showing = 0;
  for (const auto& [name, c] : step.at("cameras").items()) {
    for (const char* bin : {"before", "first_second_after", "second_second_after"})
      EXPECT_LE(c.at(bin).at("detected").get<int>(), c.at(bin).at("frames_showing_marker").get<int>()) << name;
    first += c.at("first_second_after").at("detected").get<int>();
    second += c.at("second_second_after").at("detected").get<int>();
    showing += c.at("second_second_after").at("frames_showing_marker").get<int>();
  }
  EXPECT_GT(showing, 20);  // the marker is in view of several cameras
  EXPECT_GE(second, first);
  const double after_rms = step.at("fused_rms_m_in_1s_after"), run_rms = j.at("fused_rms_m");
  EXPECT_LT(after_rms, 2.0 * run_rms);
  std::cout << "light step: detections " << first << " then " << second << " of " << showing
            << " frames showing the marker; fused " << after_rms * 1e3 << " mm RMS in the second after (run "
            << run_rms * 1e3 << " mm)" << std::endl;
  const auto [steady_code, steady_out] = run_mcloc(common + " --appearance-without light");
  ASSERT_EQ(steady_code, 0) << steady_out;
  EXPECT_TRUE(nlohmann::json::parse(steady_out).at("light_step").is_null());
}
