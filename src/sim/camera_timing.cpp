#include "multicam_localization/sim/camera_timing.hpp"

#include "sim_random.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mcl::sim {
namespace {

// Random streams of the timing model (distinct from the robot's and the renderer's).
constexpr uint64_t kPresetStream = 0xc1u;
constexpr uint64_t kLatencyStream = 0xc200u;  // + resample attempt
constexpr uint64_t kDropStream = 0xc3u;
constexpr int kLatencyAttempts = 16;

// Uniform in (-1, 1) for preset parameter `what` of camera `camera`.
double symmetric(uint64_t seed, int camera, uint64_t what) {
  return 2.0 * detail::uniform01(detail::hash(seed, kPresetStream, static_cast<uint64_t>(camera), what)) - 1.0;
}

}  // namespace

std::string CameraTiming::validate() const {
  std::ostringstream err;
  if (!(fps > 0.0 && std::isfinite(fps))) err << "fps must be > 0; ";
  if (!(std::abs(rate_drift) < 0.01)) err << "rate_drift must be within +-1 %; ";
  if (!(std::abs(stamp_drift) < 0.01)) err << "stamp_drift must be within +-1 %; ";
  if (!std::isfinite(stamp_offset_s)) err << "stamp_offset_s must be finite; ";
  if (err.tellp() == 0 && !(phase_s >= 0.0 && phase_s < period_s())) err << "phase_s must be in [0, period); ";
  if (!(latency_mean_s >= 0.0 && std::isfinite(latency_mean_s))) err << "latency_mean_s must be >= 0; ";
  if (!(latency_jitter_s >= 0.0 && std::isfinite(latency_jitter_s))) err << "latency_jitter_s must be >= 0; ";
  if (!(drop_probability >= 0.0 && drop_probability < 1.0)) err << "drop_probability must be in [0, 1); ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

TimingPreset timing_preset_from_name(const std::string& name) {
  if (name == "synchronized") return TimingPreset::kSynchronized;
  if (name == "free-running") return TimingPreset::kFreeRunning;
  throw std::invalid_argument("unknown camera timing '" + name + "': use 'synchronized' or 'free-running'");
}

std::string name_of(TimingPreset preset) {
  switch (preset) {
    case TimingPreset::kSynchronized:
      return "synchronized";
    case TimingPreset::kFreeRunning:
      return "free-running";
  }
  return "unknown";
}

std::string WheelTickTiming::validate() const {
  std::ostringstream err;
  if (!(rate_hz > 0.0 && rate_hz <= 10000.0)) err << "wheel tick rate_hz must be in (0, 10000]; ";
  if (!(stall_probability >= 0.0 && stall_probability < 1.0)) err << "stall_probability must be in [0, 1); ";
  if (stall_min_periods < 1 || stall_max_periods < stall_min_periods)
    err << "stall periods must satisfy 1 <= min <= max; ";
  if (!(backlog_spacing_s > 0.0 && backlog_spacing_s * (stall_max_periods + 1) < 1.0 / rate_hz))
    err << "backlog_spacing_s must be > 0 and the backlog shorter than a period; ";
  return err.str();
}

std::vector<double> wheel_tick_times(const WheelTickTiming& timing, double t0_s, double t1_s, uint64_t seed) {
  if (const std::string err = timing.validate(); !err.empty()) throw std::invalid_argument("wheel_tick_times: " + err);
  if (!(t1_s >= t0_s)) throw std::invalid_argument("wheel_tick_times: t1_s must be >= t0_s");
  constexpr uint64_t kTickStream = 0x7153;
  const double period = 1.0 / timing.rate_hz;
  const long n = std::lround((t1_s - t0_s) * timing.rate_hz);
  std::vector<double> times;
  for (long i = 0; i <= n;) {
    const double t = t0_s + static_cast<double>(i) * period;
    const uint64_t k = static_cast<uint64_t>(i);
    if (i > 0 && detail::uniform01(detail::hash(seed, kTickStream, k, 0)) < timing.stall_probability) {
      const int span = timing.stall_max_periods - timing.stall_min_periods + 1;
      const long missed = timing.stall_min_periods +
                          static_cast<long>(detail::hash(seed, kTickStream, k, 1) % static_cast<uint64_t>(span));
      // Samples i .. i + missed - 1 are late: the driver resumes at sample i + missed's instant and
      // runs all missed + 1 back to back.
      const double resume = t + static_cast<double>(missed) * period;
      for (long m = 0; m <= missed && i + m <= n; ++m)
        times.push_back(resume + static_cast<double>(m) * timing.backlog_spacing_s);
      i += missed + 1;
      continue;
    }
    times.push_back(t);
    ++i;
  }
  while (!times.empty() && times.back() > t1_s) times.pop_back();
  return times;
}

std::vector<CameraTiming> timing_for_preset(TimingPreset preset, int num_cameras, double fps, uint64_t seed) {
  if (num_cameras < 0) throw std::invalid_argument("timing_for_preset: num_cameras must be >= 0");
  if (!(fps > 0.0 && std::isfinite(fps))) throw std::invalid_argument("timing_for_preset: fps must be > 0");
  std::vector<CameraTiming> out(static_cast<size_t>(num_cameras));
  for (int c = 0; c < num_cameras; ++c) {
    CameraTiming& t = out[static_cast<size_t>(c)];
    t.fps = fps;
    if (preset == TimingPreset::kSynchronized) continue;  // the defaults: one shared trigger, exact stamps
    // A Raspberry Pi timelapse: its own crystal (tens of ppm), no shared trigger, frames over Wi-Fi or
    // Ethernet with some tens of ms of queueing, an occasional lost frame.
    t.rate_drift = 100e-6 * symmetric(seed, c, 0);
    t.phase_s = t.period_s() * detail::uniform01(detail::hash(seed, kPresetStream, static_cast<uint64_t>(c), 1));
    t.latency_mean_s = 0.040;
    t.latency_jitter_s = 0.015;
    t.drop_probability = 0.01;
    // Many MJPEG servers send no timestamp at all: the second camera is one of them.
    t.sends_timestamp = c != 1;
    if (t.sends_timestamp) {
      t.stamp_offset_s = 0.050 * symmetric(seed, c, 2);
      t.stamp_drift = 20e-6 * symmetric(seed, c, 3);
    }
  }
  return out;
}

int64_t first_frame_at_or_after(const CameraTiming& timing, double t_s) {
  const double period = timing.period_s();
  if (!(t_s > timing.phase_s)) return 0;
  auto i = static_cast<int64_t>(std::ceil((t_s - timing.phase_s) / period));
  // Rounding of the division: settle on the exact first index.
  while (i > 0 && timing.exposure_s(i - 1) >= t_s) --i;
  while (timing.exposure_s(i) < t_s) ++i;
  return i;
}

FrameEvent frame_event(const std::vector<CameraTiming>& timing, int camera, int64_t index, uint64_t seed) {
  if (camera < 0 || camera >= static_cast<int>(timing.size()))
    throw std::invalid_argument("frame_event: camera " + std::to_string(camera) + " is not in the timing list (" +
                                std::to_string(timing.size()) + " cameras)");
  if (index < 0) throw std::invalid_argument("frame_event: frame index must be >= 0");
  const CameraTiming& t = timing[static_cast<size_t>(camera)];
  const auto cam = static_cast<uint64_t>(camera);
  const auto idx = static_cast<uint64_t>(index);
  FrameEvent e;
  e.camera = camera;
  e.index = index;
  e.exposure_s = t.exposure_s(index);
  if (t.sends_timestamp) e.camera_stamp_s = t.camera_clock_s(e.exposure_s);
  double latency = t.latency_mean_s;
  if (t.latency_jitter_s > 0.0) {
    // Truncated normal by rejection: a frame cannot arrive before it is read out and sent.
    const double floor = std::min(kMinLatencyS, t.latency_mean_s);
    latency = floor;
    for (int k = 0; k < kLatencyAttempts; ++k) {
      const double l = t.latency_mean_s + t.latency_jitter_s * detail::gaussian(seed, kLatencyStream + k, cam, idx);
      if (l >= floor) {
        latency = l;
        break;
      }
    }
  }
  e.arrival_s = e.exposure_s + latency;
  e.dropped =
      t.drop_probability > 0.0 && detail::uniform01(detail::hash(seed, kDropStream, cam, idx)) < t.drop_probability;
  return e;
}

std::vector<FrameEvent> frame_schedule(const std::vector<CameraTiming>& timing, double t0_s, double t1_s,
                                       uint64_t seed) {
  std::vector<FrameEvent> events;
  for (int c = 0; c < static_cast<int>(timing.size()); ++c) {
    const CameraTiming& t = timing[static_cast<size_t>(c)];
    const std::string problem = t.validate();
    if (!problem.empty()) throw std::invalid_argument("frame_schedule: camera " + std::to_string(c) + ": " + problem);
    for (int64_t i = first_frame_at_or_after(t, t0_s); t.exposure_s(i) < t1_s; ++i)
      events.push_back(frame_event(timing, c, i, seed));
  }
  std::sort(events.begin(), events.end(), [](const FrameEvent& a, const FrameEvent& b) {
    if (a.arrival_s != b.arrival_s) return a.arrival_s < b.arrival_s;
    if (a.camera != b.camera) return a.camera < b.camera;
    return a.index < b.index;
  });
  return events;
}

ExposureClock::ExposureClock(std::vector<CameraTiming> timing, uint64_t seed, double t0_s)
    : timing_(std::move(timing)), seed_(seed) {
  if (timing_.empty()) throw std::invalid_argument("ExposureClock: no cameras");
  for (size_t c = 0; c < timing_.size(); ++c) {
    const std::string problem = timing_[c].validate();
    if (!problem.empty()) throw std::invalid_argument("ExposureClock: camera " + std::to_string(c) + ": " + problem);
    next_index_.push_back(first_frame_at_or_after(timing_[c], t0_s));
  }
  find_next();
}

void ExposureClock::find_next() {
  size_t best = 0;
  for (size_t c = 1; c < timing_.size(); ++c)
    if (timing_[c].exposure_s(next_index_[c]) < timing_[best].exposure_s(next_index_[best])) best = c;
  next_ = frame_event(timing_, static_cast<int>(best), next_index_[best], seed_);
}

FrameEvent ExposureClock::pop() {
  const FrameEvent e = next_;
  ++next_index_[static_cast<size_t>(e.camera)];
  find_next();
  return e;
}

int64_t ExposureClock::skip_before(double t_s) {
  int64_t skipped = 0;
  for (size_t c = 0; c < timing_.size(); ++c) {
    const int64_t first = first_frame_at_or_after(timing_[c], t_s);
    if (first > next_index_[c]) {
      skipped += first - next_index_[c];
      next_index_[c] = first;
    }
  }
  find_next();
  return skipped;
}

}  // namespace mcl::sim
