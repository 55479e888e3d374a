// The triangulator's health summary: silent cameras, the fix rate per report window, and which
// message its diagnostics show.
#include "multicam_localization/detect/fix_health.hpp"

#include <gtest/gtest.h>

using mcl::detect::FixHealth;

TEST(FixHealth, SilentCamerasRateAndSummary) {
  FixHealth h({"cam1", "cam2", "cam3"}, 2.0, 100.0);
  EXPECT_EQ(h.silent_cameras(100.0), "cam1, cam2, cam3");  // none seen yet
  auto r = h.report(101.0, 0, 0, "none");
  EXPECT_EQ(r.level, FixHealth::Level::kError);
  EXPECT_EQ(r.message, "no detections received from any camera");
  EXPECT_EQ(r.silent, "cam1, cam2, cam3");

  h.observed(0, 101.5);
  h.observed(1, 101.5);
  r = h.report(102.0, 0, 4, "no fix: too few cameras");
  EXPECT_EQ(r.level, FixHealth::Level::kWarn);
  EXPECT_EQ(r.message, "no fix: too few cameras");

  h.observed(0, 103.5);
  h.observed(1, 102.5);
  h.observed(2, 102.5);
  r = h.report(104.0, 10, 14, "none");  // 10 fixes in 2 s, every camera within 2 s
  EXPECT_EQ(r.level, FixHealth::Level::kOk);
  EXPECT_DOUBLE_EQ(r.rate_hz, 5.0);
  EXPECT_EQ(r.message, "fixing at 5.000000 Hz");
  EXPECT_EQ(r.silent, "");

  h.observed(0, 104.5);
  h.observed(2, 104.5);
  r = h.report(105.0, 14, 18, "none");  // cam2 last seen at 102.5: silent
  EXPECT_EQ(r.level, FixHealth::Level::kWarn);
  EXPECT_EQ(r.message, "fixing at 4.000000 Hz without cam2 (no observations)");
  EXPECT_EQ(r.silent, "cam2");

  r = h.report(105.0, 14, 18, "none");  // no time passed, nothing new
  EXPECT_EQ(r.rate_hz, 0.0);
  EXPECT_EQ(r.level, FixHealth::Level::kError);
}

// The real cause first: missing tf (not calibrated) and missing camera_info, then the fix's error.
TEST(FixHealth, NoFixReasonNamesMissingTfAndCameraInfo) {
  using mcl::detect::no_fix_reason;
  EXPECT_EQ(no_fix_reason({}, {}, "map", "not enough cameras see the target"),
            "no fix: not enough cameras see the target");
  const std::string tf = no_fix_reason({}, {"cam1_optical", "cam2_optical"}, "map", "fewer than 2 cameras");
  EXPECT_EQ(tf.rfind("no fix: no tf map -> cam1_optical, cam2_optical (the cameras are not calibrated yet", 0), 0u)
      << tf;
  EXPECT_NE(tf.find("/extrinsic_calibrator/calibrate"), std::string::npos) << tf;
  EXPECT_NE(tf.find("; so: fewer than 2 cameras"), std::string::npos) << tf;
  const std::string info = no_fix_reason({"cam3 (K is zero)"}, {}, "map", "x");
  EXPECT_EQ(info.rfind("no fix: no usable camera_info from cam3 (K is zero)", 0), 0u) << info;
  EXPECT_EQ(info.find("no tf"), std::string::npos) << info;
}

// Tabulated 99.9 % quantiles of chi-square (NIST/SEMATECH e-Handbook, table 1.3.6.7.4).
TEST(AsynchronyMonitor, Chi2QuantileMatchesTable) {
  const std::vector<std::pair<int, double>> table{{1, 10.828}, {2, 13.816}, {3, 16.266},
                                                  {5, 20.515}, {9, 27.877}, {10, 29.588}};
  for (const auto& [dof, q] : table) EXPECT_NEAR(mcl::detect::chi2_quantile_999(dof), q, 0.001) << dof;
}

TEST(AsynchronyMonitor, WarnsOnStampSpreadOrInconsistentRays) {
  mcl::detect::AsynchronyMonitor m({0.05, 0.2, 10});
  EXPECT_EQ(m.warning(), "");
  // Simultaneous frames with chi2 at its expectation (2n - 3 = 5 for 4 cameras): quiet.
  for (int k = 0; k < 10; ++k) m.add({1.0, 1.01, 1.0, 1.02}, false, 5.0, 0);
  EXPECT_EQ(m.warning(), "");
  EXPECT_NEAR(m.last_spread_s(), 0.02, 1e-12);
  // Two of ten fixes with a 0.1 s spread: 20 % is not over the fraction; a third is.
  m.add({1.0, 1.1}, false, 0.5, 0);
  m.add({1.0, 1.1}, false, 0.5, 0);
  EXPECT_EQ(m.warning(), "");
  m.add({1.0, 1.1}, false, 0.5, 0);
  EXPECT_NE(m.warning().find("3 of the last 10 fixes tried combine frames stamped more than 0.050 s apart"),
            std::string::npos)
      << m.warning();
  EXPECT_EQ(m.spread_fixes(), 3);
  // The window forgets: ten good fixes later it is quiet again.
  for (int k = 0; k < 10; ++k) m.add({2.0, 2.0, 2.0}, false, 1.0, 0);
  EXPECT_EQ(m.warning(), "");
  // Same stamps but rays that disagree: chi2 far over the quantile, or a rejected camera.
  for (int k = 0; k < 3; ++k) m.add({3.0, 3.0, 3.0, 3.0}, false, 40.0, 0);
  EXPECT_NE(m.warning().find("in 3 of the last 10 fixes tried the cameras' rays disagree"), std::string::npos)
      << m.warning();
  for (int k = 0; k < 10; ++k) m.add({4.0, 4.0, 4.0}, false, 16.0, 0);  // 3 dof: 16.0 < 16.27
  EXPECT_EQ(m.warning(), "");
  for (int k = 0; k < 2; ++k) m.add({5.0, 5.0, 5.0}, false, 1.0, 1);
  EXPECT_EQ(m.warning(), "");
  m.add_disagreement();  // a failed fix: its cameras were all rejected
  EXPECT_NE(m.warning().find("rays disagree"), std::string::npos) << m.warning();
  EXPECT_EQ(m.inconsistent_fixes(), 6);
  EXPECT_EQ(m.spread_fixes(), 3);
}
