// When each simulated camera exposes a frame, what stamp it sends and when the host receives it.
// A real lab's cameras run on their own clocks: each has its own capture period and phase, sends an
// X-Timestamp in its own (offset, drifting) clock or none at all, and its frames reach the host after
// a jittered transport latency, some never. The same (timing, seed, camera, index) always gives the
// same frame event, so the ROS node (online) and mcloc (offline) see identical frames.
//
// All times are true time in seconds since the start of the simulation unless named otherwise.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mcl::sim {

struct CameraTiming {
  double fps = 10.0;              // nominal capture rate
  double rate_drift = 0.0;        // capture clock rate error: period = 1/fps * (1 + rate_drift)
  double phase_s = 0.0;           // first exposure instant (true time), in [0, period)
  bool sends_timestamp = true;    // false: the camera sends no X-Timestamp
  double stamp_offset_s = 0.0;    // camera clock - true time (at true time 0)
  double stamp_drift = 0.0;       // camera clock rate error (camera clock = t*(1+stamp_drift) + stamp_offset_s)
  double latency_mean_s = 0.0;    // exposure -> arrival at the host
  double latency_jitter_s = 0.0;  // std of the latency (truncated so arrival >= exposure + 5 ms)
  double drop_probability = 0.0;  // a frame is lost in transport

  // True capture period: 1/fps * (1 + rate_drift).
  double period_s() const { return (1.0 / fps) * (1.0 + rate_drift); }
  // True exposure instant of frame `index`: phase + index * period.
  double exposure_s(int64_t index) const { return phase_s + static_cast<double>(index) * period_s(); }
  // The camera's clock at true time t: t * (1 + stamp_drift) + stamp_offset_s.
  double camera_clock_s(double t) const { return t * (1.0 + stamp_drift) + stamp_offset_s; }
  // Empty when usable; otherwise what is wrong (fps > 0, |drifts| < 1 %, phase in [0, period),
  // latency and jitter >= 0, drop probability in [0, 1)).
  std::string validate() const;
};

// Latencies drawn with jitter never go below this (nor below the mean, for a mean under it).
constexpr double kMinLatencyS = 0.005;

enum class TimingPreset { kSynchronized, kFreeRunning };
// "synchronized" | "free-running"; throws std::invalid_argument naming the valid values.
TimingPreset timing_preset_from_name(const std::string& name);
std::string name_of(TimingPreset preset);

// Per-camera timing of a preset, seeded.
// synchronized: phase 0, exact stamps (sends_timestamp, offset 0), no latency jitter (latency 0), no drops.
// free-running: random phase over the whole period, rate_drift ~ U(+-100 ppm), latency 40 +- 15 ms,
// camera clocks off by up to +-50 ms (uniform), stamp_drift ~ U(+-20 ppm), 1 % drops, and camera
// index 1 (the second camera) sends no timestamp.
// Throws std::invalid_argument for num_cameras < 0 or fps <= 0.
std::vector<CameraTiming> timing_for_preset(TimingPreset preset, int num_cameras, double fps, uint64_t seed);

// The wheel driver's sampling of the encoder counters: nominally every 1/rate_hz; a period stalls
// with stall_probability, and then 2-6 periods pass without a sample, after which the driver runs
// its missed samples back to back, backlog_spacing_s apart (as a ROS timer catches up on a loaded
// host: sim_lab's own 50 Hz timer on this 2-core machine during make demo left 15 % of its
// intervals over 30 ms and 9 % under 5 ms). Each sample is taken, and stamped, when it runs.
struct WheelTickTiming {
  double rate_hz = 50.0;
  double stall_probability = 0.0;
  int stall_min_periods = 2, stall_max_periods = 6;
  double backlog_spacing_s = 1e-4;
  // Empty when usable; otherwise what is wrong.
  std::string validate() const;
};
// The sample instants from t0_s to t1_s (sorted, the first at t0_s), seeded. Throws
// std::invalid_argument when timing.validate() fails or t1_s < t0_s.
std::vector<double> wheel_tick_times(const WheelTickTiming& timing, double t0_s, double t1_s, uint64_t seed);

struct FrameEvent {
  int camera = 0;
  int64_t index = 0;                     // frame number of this camera (0, 1, ...)
  double exposure_s = 0.0;               // true exposure instant (ground truth is taken here)
  std::optional<double> camera_stamp_s;  // the X-Timestamp it sends, in its own clock; nullopt if none
  double arrival_s = 0.0;                // when the host receives it
  bool dropped = false;                  // lost in transport (never arrives)

  /// Arrival after the true exposure (s).
  double latency_s() const { return arrival_s - exposure_s; }
};

// Frame i of camera c: exposure = phase + i * period; latency/drop drawn from a hash of (seed, camera, index)
// so the same frame gets the same draws wherever it is asked for (sim_lab online, mcloc offline).
// Throws std::invalid_argument for a camera outside the list or index < 0.
FrameEvent frame_event(const std::vector<CameraTiming>& timing, int camera, int64_t index, uint64_t seed);

// Every frame of every camera exposed in [t0_s, t1_s), sorted by arrival_s (dropped ones included,
// flagged; ties by camera, then index).
std::vector<FrameEvent> frame_schedule(const std::vector<CameraTiming>& timing, double t0_s, double t1_s,
                                       uint64_t seed);

// The first frame index of a camera exposed at or after t (0 for t before the phase).
int64_t first_frame_at_or_after(const CameraTiming& timing, double t_s);

// Walks every camera's frames in exposure order (ties by camera), from t0_s on: what a live
// simulator renders next. The events are frame_event()'s, so online and offline runs agree.
class ExposureClock {
 public:
  // Throws std::invalid_argument for an empty list or an invalid timing.
  ExposureClock(std::vector<CameraTiming> timing, uint64_t seed, double t0_s = 0.0);
  // The next frame to expose.
  const FrameEvent& next() const { return next_; }
  // Returns next() and moves past it.
  FrameEvent pop();
  // Moves every camera past its frames exposed before t_s (catching up after a stall); returns how
  // many frames were skipped.
  int64_t skip_before(double t_s);

 private:
  /// Sets next_ to the earliest next exposure over the cameras (ties: the lowest camera index).
  void find_next();
  std::vector<CameraTiming> timing_;
  uint64_t seed_;
  std::vector<int64_t> next_index_;
  FrameEvent next_;
};

}  // namespace mcl::sim
