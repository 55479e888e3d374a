// The camera timing model: exposure instants, camera clocks and latencies against their closed
// forms, the free-running preset's statistics over many frames, determinism and the schedule order.
#include "multicam_localization/sim/camera_timing.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

using mcl::sim::CameraTiming;
using mcl::sim::FrameEvent;
using mcl::sim::TimingPreset;
using mcl::sim::wheel_tick_times;
using mcl::sim::WheelTickTiming;

namespace {

double mean_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double sd_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

}  // namespace

TEST(CameraTiming, PresetNamesRoundTripAndUnknownNamesSayWhatIsValid) {
  for (TimingPreset p : {TimingPreset::kSynchronized, TimingPreset::kFreeRunning})
    EXPECT_EQ(mcl::sim::timing_preset_from_name(mcl::sim::name_of(p)), p);
  try {
    mcl::sim::timing_preset_from_name("free_running");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("free_running"), std::string::npos) << what;
    EXPECT_NE(what.find("synchronized"), std::string::npos) << what;
    EXPECT_NE(what.find("free-running"), std::string::npos) << what;
  }
}

TEST(CameraTiming, ExposuresStampsAndArrivalsFollowTheClosedForms) {
  CameraTiming t;
  t.fps = 10.0;
  t.rate_drift = 80e-6;
  t.phase_s = 0.037;
  t.stamp_offset_s = -0.021;
  t.stamp_drift = 15e-6;
  t.latency_mean_s = 0.030;  // no jitter: the latency is exactly the mean
  ASSERT_EQ(t.validate(), "");
  const std::vector<CameraTiming> timing = {t};
  const double period = 0.1 * (1.0 + 80e-6);
  EXPECT_DOUBLE_EQ(t.period_s(), period);
  for (int64_t i : {0, 1, 7, 1000, 360000}) {
    const FrameEvent e = mcl::sim::frame_event(timing, 0, i, 5);
    EXPECT_EQ(e.camera, 0);
    EXPECT_EQ(e.index, i);
    EXPECT_NEAR(e.exposure_s, 0.037 + static_cast<double>(i) * period, 1e-9);
    ASSERT_TRUE(e.camera_stamp_s.has_value());
    EXPECT_NEAR(*e.camera_stamp_s, e.exposure_s * (1.0 + 15e-6) - 0.021, 1e-9);
    EXPECT_NEAR(e.arrival_s, e.exposure_s + 0.030, 1e-12);
    EXPECT_FALSE(e.dropped);
  }
  // After 10 h the drifting capture clock is 2.88 s (80 ppm) later than the nominal 10 fps one.
  const FrameEvent late = mcl::sim::frame_event(timing, 0, 360000, 5);
  EXPECT_NEAR(late.exposure_s - (0.037 + 36000.0), 36000.0 * 80e-6, 1e-6);
  EXPECT_EQ(mcl::sim::first_frame_at_or_after(t, 0.0), 0);
  EXPECT_EQ(mcl::sim::first_frame_at_or_after(t, t.exposure_s(12)), 12);
  EXPECT_EQ(mcl::sim::first_frame_at_or_after(t, t.exposure_s(12) + 1e-9), 13);
  EXPECT_THROW(mcl::sim::frame_event(timing, 1, 0, 5), std::invalid_argument);
  EXPECT_THROW(mcl::sim::frame_event(timing, 0, -1, 5), std::invalid_argument);
}

TEST(CameraTiming, SynchronizedIsOneTriggerWithExactStamps) {
  const auto timing = mcl::sim::timing_for_preset(TimingPreset::kSynchronized, 4, 10.0, 3);
  ASSERT_EQ(timing.size(), 4u);
  const auto events = mcl::sim::frame_schedule(timing, 0.0, 10.0, 3);
  ASSERT_EQ(events.size(), 400u);
  for (const auto& e : events) {
    EXPECT_NEAR(e.exposure_s, 0.1 * static_cast<double>(e.index), 1e-12);
    ASSERT_TRUE(e.camera_stamp_s.has_value());
    EXPECT_EQ(*e.camera_stamp_s, e.exposure_s);
    EXPECT_EQ(e.arrival_s, e.exposure_s);
    EXPECT_FALSE(e.dropped);
  }
}

TEST(CameraTiming, FreeRunningPresetHasTheLabsStatistics) {
  const int n = 4;
  std::vector<double> latencies, offsets, phases_frac;
  long frames = 0, dropped = 0;
  int without_stamps = 0;
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    const auto timing = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, n, 10.0, seed);
    ASSERT_EQ(timing.size(), static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      const CameraTiming& t = timing[static_cast<size_t>(c)];
      EXPECT_EQ(t.validate(), "") << "seed " << seed << " camera " << c;
      EXPECT_LE(std::abs(t.rate_drift), 100e-6);
      EXPECT_GE(t.phase_s, 0.0);
      EXPECT_LT(t.phase_s, t.period_s());
      phases_frac.push_back(t.phase_s / t.period_s());
      EXPECT_EQ(t.sends_timestamp, c != 1) << "camera index 1 (and only it) sends no timestamp";
      if (t.sends_timestamp) {
        EXPECT_LE(std::abs(t.stamp_offset_s), 0.050);
        EXPECT_LE(std::abs(t.stamp_drift), 20e-6);
        offsets.push_back(t.stamp_offset_s);
      }
      without_stamps += t.sends_timestamp ? 0 : 1;
    }
    for (const auto& e : mcl::sim::frame_schedule(timing, 0.0, 60.0, seed)) {
      ++frames;
      dropped += e.dropped ? 1 : 0;
      latencies.push_back(e.latency_s());
      EXPECT_GE(e.latency_s(), mcl::sim::kMinLatencyS - 1e-12);
      EXPECT_EQ(e.camera_stamp_s.has_value(), e.camera != 1);
    }
  }
  EXPECT_EQ(without_stamps, 50);
  // 50 seeds x 4 cameras x 600 frames.
  ASSERT_NEAR(static_cast<double>(frames), 120000.0, 200.0);
  // 40 +- 15 ms, truncated at 5 ms (2.3 sigma below the mean): mean 40.4 ms, sd 14.5 ms.
  EXPECT_NEAR(mean_of(latencies), 0.0404, 0.0005);
  EXPECT_NEAR(sd_of(latencies), 0.0145, 0.0005);
  // 1 % drops: 1200 of 120000, binomial sd ~ 34.
  EXPECT_NEAR(static_cast<double>(dropped) / static_cast<double>(frames), 0.01, 0.0015);
  // Offsets uniform in +-50 ms: mean 0, sd 50 / sqrt(3) = 28.9 ms (150 cameras: se of the sd ~ 1.2 ms).
  EXPECT_NEAR(mean_of(offsets), 0.0, 0.008);
  EXPECT_NEAR(sd_of(offsets), 0.0289, 0.005);
  // Phases over the whole period: uniform on [0, 1) of the period (sd 0.289).
  EXPECT_NEAR(mean_of(phases_frac), 0.5, 0.07);
  EXPECT_NEAR(sd_of(phases_frac), 0.289, 0.04);
}

TEST(CameraTiming, SameSeedSameEventsAnywhereOtherSeedOtherEvents) {
  const auto a = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 7);
  const auto b = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 7);
  const auto c = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 8);
  int differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].phase_s, b[i].phase_s);
    EXPECT_EQ(a[i].stamp_offset_s, b[i].stamp_offset_s);
    differ += a[i].phase_s != c[i].phase_s ? 1 : 0;
  }
  EXPECT_EQ(differ, 4);
  // The schedule of [20, 30) holds the very events asked for one by one (as sim_lab online and
  // mcloc offline ask for them), and so does the middle of a longer schedule.
  const auto schedule = mcl::sim::frame_schedule(a, 20.0, 30.0, 7);
  const auto longer = mcl::sim::frame_schedule(a, 0.0, 60.0, 7);
  ASSERT_FALSE(schedule.empty());
  for (const auto& e : schedule) {
    const FrameEvent again = mcl::sim::frame_event(b, e.camera, e.index, 7);
    EXPECT_EQ(again.exposure_s, e.exposure_s);
    EXPECT_EQ(again.arrival_s, e.arrival_s);
    EXPECT_EQ(again.dropped, e.dropped);
    EXPECT_EQ(again.camera_stamp_s, e.camera_stamp_s);
    EXPECT_GE(e.exposure_s, 20.0);
    EXPECT_LT(e.exposure_s, 30.0);
    const auto it = std::find_if(longer.begin(), longer.end(),
                                 [&](const FrameEvent& l) { return l.camera == e.camera && l.index == e.index; });
    ASSERT_NE(it, longer.end());
    EXPECT_EQ(it->arrival_s, e.arrival_s);
  }
  // Every frame exposed in the interval is there: about 100 per camera.
  for (int cam = 0; cam < 4; ++cam) {
    const auto count =
        std::count_if(schedule.begin(), schedule.end(), [&](const FrameEvent& e) { return e.camera == cam; });
    EXPECT_NEAR(static_cast<double>(count), 100.0, 1.0);
  }
  // Another seed draws other latencies for the same frame.
  EXPECT_NE(mcl::sim::frame_event(a, 0, 10, 7).arrival_s, mcl::sim::frame_event(a, 0, 10, 8).arrival_s);
}

TEST(CameraTiming, ScheduleIsSortedByArrivalAndInterleavesCameras) {
  const auto timing = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 11);
  const auto events = mcl::sim::frame_schedule(timing, 0.0, 30.0, 11);
  ASSERT_GT(events.size(), 1000u);
  for (size_t i = 1; i < events.size(); ++i) EXPECT_LE(events[i - 1].arrival_s, events[i].arrival_s);
  // Sorted by arrival, not by exposure: with 15 ms of jitter some later exposures arrive first.
  int overtaken = 0;
  for (size_t i = 1; i < events.size(); ++i) overtaken += events[i].exposure_s < events[i - 1].exposure_s ? 1 : 0;
  EXPECT_GT(overtaken, 10);
  // Free-running phases: the four cameras' exposures are not simultaneous.
  for (size_t a = 0; a < 4; ++a)
    for (size_t b = a + 1; b < 4; ++b) EXPECT_GT(std::abs(timing[a].phase_s - timing[b].phase_s), 1e-6);
}

TEST(CameraTiming, InvalidTimingIsRefusedWithTheReason) {
  CameraTiming t;
  t.phase_s = 0.2;  // beyond the 0.1 s period
  EXPECT_NE(t.validate().find("phase_s"), std::string::npos);
  t.phase_s = 0.0;
  t.drop_probability = 1.0;
  EXPECT_NE(t.validate().find("drop_probability"), std::string::npos);
  EXPECT_THROW(mcl::sim::frame_schedule({t}, 0.0, 1.0, 1), std::invalid_argument);
  EXPECT_THROW(mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 2, 0.0, 1), std::invalid_argument);
}

// The lab resolves its cameras' timing from the preset, its fps and its seed, and answers frame
// events with its seed; an explicit timing list must match the cameras.
TEST(CameraTiming, LabResolvesItsPresetWithItsSeed) {
  mcl::sim::LabParams cfg = mcl::sim::LabParams::default_lab();
  cfg.render.supersampling = 1;
  EXPECT_EQ(cfg.timing, TimingPreset::kFreeRunning);  // the default everywhere
  const mcl::sim::Lab lab(cfg, 21);
  const auto expected = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 21);
  ASSERT_EQ(lab.camera_timing().size(), 4u);
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(lab.camera_timing()[static_cast<size_t>(c)].phase_s, expected[static_cast<size_t>(c)].phase_s);
    const FrameEvent a = lab.frame_event(c, 42), b = mcl::sim::frame_event(expected, c, 42, 21);
    EXPECT_EQ(a.arrival_s, b.arrival_s);
    EXPECT_EQ(a.camera_stamp_s, b.camera_stamp_s);
  }
  EXPECT_EQ(lab.frame_schedule(0.0, 5.0).size(), mcl::sim::frame_schedule(expected, 0.0, 5.0, 21).size());

  cfg.timing = TimingPreset::kSynchronized;
  cfg.fps = 5.0;
  const mcl::sim::Lab sync(cfg, 21);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(sync.frame_event(c, 3).exposure_s, 0.6, 1e-12);

  cfg.camera_timing.assign(3, CameraTiming{});
  try {
    const mcl::sim::Lab bad(cfg, 21);
    FAIL() << "3 timings for 4 cameras accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera_timing"), std::string::npos) << e.what();
  }
}

// The live walk yields exactly the schedule's frames, in exposure order, and skips ahead on demand.
TEST(CameraTiming, ExposureClockWalksTheFramesInExposureOrder) {
  const auto timing = mcl::sim::timing_for_preset(TimingPreset::kFreeRunning, 4, 10.0, 13);
  auto expected = mcl::sim::frame_schedule(timing, 2.0, 12.0, 13);
  std::sort(expected.begin(), expected.end(), [](const FrameEvent& a, const FrameEvent& b) {
    return a.exposure_s != b.exposure_s ? a.exposure_s < b.exposure_s : a.camera < b.camera;
  });
  mcl::sim::ExposureClock clock(timing, 13, 2.0);
  for (const auto& e : expected) {
    const FrameEvent got = clock.pop();
    ASSERT_EQ(got.camera, e.camera);
    ASSERT_EQ(got.index, e.index);
    EXPECT_EQ(got.arrival_s, e.arrival_s);
    EXPECT_EQ(got.dropped, e.dropped);
  }
  EXPECT_GE(clock.next().exposure_s, 12.0);
  // A 5 s stall: about 50 frames per camera are skipped, and the walk resumes at 17 s.
  const int64_t skipped = clock.skip_before(17.0);
  EXPECT_NEAR(static_cast<double>(skipped), 200.0, 4.0);
  EXPECT_GE(clock.next().exposure_s, 17.0);
  EXPECT_LT(clock.next().exposure_s, 17.1);
  // Synchronized cameras expose together; ties go by camera.
  mcl::sim::ExposureClock sync(mcl::sim::timing_for_preset(TimingPreset::kSynchronized, 3, 10.0, 1), 1);
  for (int64_t i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) {
      const FrameEvent e = sync.pop();
      EXPECT_EQ(e.camera, c);
      EXPECT_EQ(e.index, i);
    }
  EXPECT_THROW(mcl::sim::ExposureClock({}, 1), std::invalid_argument);
}

// The wheel driver's stalls: a steady driver samples on the grid; a stalling one misses 2-6 periods
// with the given probability and then takes every missed sample back to back, 0.1 ms apart. Sorted,
// nothing lost (one sample per period), the stall fraction as asked, seeded, bad timing refused.
TEST(WheelTickTiming, StallsThenTheBacklogBackToBack) {
  WheelTickTiming steady;
  const auto grid = wheel_tick_times(steady, 2.0, 62.0, 1);
  ASSERT_EQ(grid.size(), 3001u);
  for (size_t i = 0; i < grid.size(); ++i) EXPECT_NEAR(grid[i], 2.0 + 0.02 * static_cast<double>(i), 1e-9);

  WheelTickTiming stalling;
  stalling.stall_probability = 0.1;
  const auto times = wheel_tick_times(stalling, 2.0, 62.0, 1);
  EXPECT_EQ(times.size(), grid.size());  // every period's sample is taken, late or not
  EXPECT_DOUBLE_EQ(times.front(), 2.0);
  int stalls = 0, backlog = 0;
  for (size_t i = 1; i < times.size(); ++i) {
    const double dt = times[i] - times[i - 1];
    ASSERT_GT(dt, 0.0) << i;
    if (dt > 0.03) {
      ++stalls;
      EXPECT_LE(dt, 0.02 * 7 + 1e-9) << i;  // at most 6 missed periods
    } else if (dt < 0.005) {
      ++backlog;
      EXPECT_NEAR(dt, 1e-4, 1e-9) << i;
    } else {
      EXPECT_NEAR(dt, 0.02, 0.0007) << i;  // steady, or after a backlog: shorter by its 0.1 ms steps
    }
  }
  // A stall starts in 10 % of the periods that are not already in one (4 missed on average).
  const double started = static_cast<double>(stalls) / (3000.0 - 4.0 * stalls);
  EXPECT_NEAR(started, 0.1, 0.02);
  EXPECT_GE(backlog, 2 * stalls);
  EXPECT_EQ(wheel_tick_times(stalling, 2.0, 62.0, 1), times);
  EXPECT_NE(wheel_tick_times(stalling, 2.0, 62.0, 2), times);

  WheelTickTiming bad = stalling;
  bad.stall_probability = 1.0;
  EXPECT_THROW(wheel_tick_times(bad, 0.0, 1.0, 1), std::invalid_argument);
  bad = stalling;
  bad.backlog_spacing_s = 0.01;  // a backlog longer than a period would overlap the next sample
  EXPECT_THROW(wheel_tick_times(bad, 0.0, 1.0, 1), std::invalid_argument);
  EXPECT_THROW(wheel_tick_times(steady, 1.0, 0.0, 1), std::invalid_argument);
}
