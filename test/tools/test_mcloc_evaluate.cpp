// mcloc evaluate on the simulated default lab (render -> JPEG q10 -> decode -> blob -> triangulate):
// the keys users script against, and errors that hold against the simulator's ground truth.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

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
