// The triangulator's health summary: silent cameras, the fix rate per report window, and which
// message its diagnostics show.
#include "multicam_localization/geometry/fix_health.hpp"

#include <gtest/gtest.h>

using mcl::geometry::FixHealth;

TEST(FixHealth, SilentCamerasRateAndSummary) {
  FixHealth h({"cam1", "cam2", "cam3"}, 2.0, 100.0);
  EXPECT_EQ(h.silent_cameras(100.0), "cam1, cam2, cam3");  // none seen yet
  auto r = h.report(101.0, 0, 0, "none");
  EXPECT_EQ(r.level, FixHealth::Level::Error);
  EXPECT_EQ(r.message, "no detections received from any camera");
  EXPECT_EQ(r.silent, "cam1, cam2, cam3");

  h.observed(0, 101.5);
  h.observed(1, 101.5);
  r = h.report(102.0, 0, 4, "no fix: too few cameras");
  EXPECT_EQ(r.level, FixHealth::Level::Warn);
  EXPECT_EQ(r.message, "no fix: too few cameras");

  h.observed(0, 103.5);
  h.observed(1, 102.5);
  h.observed(2, 102.5);
  r = h.report(104.0, 10, 14, "none");  // 10 fixes in 2 s, every camera within 2 s
  EXPECT_EQ(r.level, FixHealth::Level::Ok);
  EXPECT_DOUBLE_EQ(r.rate_hz, 5.0);
  EXPECT_EQ(r.message, "fixing at 5.000000 Hz");
  EXPECT_EQ(r.silent, "");

  h.observed(0, 104.5);
  h.observed(2, 104.5);
  r = h.report(105.0, 14, 18, "none");  // cam2 last seen at 102.5: silent
  EXPECT_EQ(r.level, FixHealth::Level::Warn);
  EXPECT_EQ(r.message, "fixing at 4.000000 Hz without cam2 (no observations)");
  EXPECT_EQ(r.silent, "cam2");

  r = h.report(105.0, 14, 18, "none");  // no time passed, nothing new
  EXPECT_EQ(r.rate_hz, 0.0);
  EXPECT_EQ(r.level, FixHealth::Level::Error);
}
