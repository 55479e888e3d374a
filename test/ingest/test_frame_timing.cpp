#include "multicam_localization/ingest/frame_timing.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace mcl::ingest;

TEST(FrameTiming, ServerStampUsedOnlyWhenSane) {
  const double receipt = 1000.0;
  auto s = choose_stamp(999.95, receipt, 0.03);
  EXPECT_TRUE(s.from_server);
  EXPECT_DOUBLE_EQ(s.stamp_s, 999.95);
  s = choose_stamp(std::nullopt, receipt, 0.03);
  EXPECT_FALSE(s.from_server);
  EXPECT_DOUBLE_EQ(s.stamp_s, 999.97);
  EXPECT_FALSE(choose_stamp(900.0, receipt, 0.0).from_server);   // camera clock minutes behind
  EXPECT_FALSE(choose_stamp(1001.0, receipt, 0.0).from_server);  // from the future
  EXPECT_FALSE(choose_stamp(std::nan(""), receipt, 0.0).from_server);
}

TEST(FrameTiming, RateLimiterKeepsPhase) {
  RateLimiter limiter(10.0);
  int passed = 0;
  for (int i = 0; i < 300; ++i) passed += limiter.accept(i / 30.0) ? 1 : 0;  // 10 s at 30 fps
  EXPECT_EQ(passed, 100);
  RateLimiter all(0);
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(all.accept(i * 0.001));
}

TEST(FrameTiming, RateMeterCountsTheWindow) {
  RateMeter meter(2.0);
  for (int i = 0; i < 100; ++i) meter.add(i * 0.1, 1000);  // 10 Hz, 10 kB/s, for 10 s
  EXPECT_NEAR(meter.rate(9.9), 10.0, 0.51);
  EXPECT_NEAR(meter.size_rate(9.9), 10000.0, 510);
  EXPECT_EQ(meter.rate(100.0), 0.0);
}

TEST(DropRate, TheShareOfDroppedPartsOverTheWindow) {
  mcl::ingest::DropRate rate(10.0);
  EXPECT_EQ(rate.fraction(), 0.0);
  // 15 parts/s, one dropped at t = 2: 1 of the 150 parts of the window.
  for (int t = 0; t <= 10; ++t) rate.update(t, 15u * t, t >= 2 ? 1u : 0u);
  EXPECT_NEAR(rate.fraction(), 1.0 / 150.0, 1e-12);
  // Twenty seconds later the drop has left the window.
  for (int t = 11; t <= 30; ++t) rate.update(t, 15u * t, 1u);
  EXPECT_EQ(rate.fraction(), 0.0);
  // A burst: half of the next 10 s dropped.
  for (int t = 31; t <= 40; ++t) rate.update(t, 15u * t, 1u + 8u * (t - 30));
  EXPECT_NEAR(rate.fraction(), 80.0 / 150.0, 1e-12);
}
