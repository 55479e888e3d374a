// Time bookkeeping for an ingested stream, shared by the mjpeg_camera node and mcloc ingest:
// which stamp a frame gets, the optional rate limit, and windowed fps / bytes-per-second meters.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>

namespace mcl::ingest {

// When a frame arrived (MjpegStreamClient hands it with each frame).
struct FrameTiming {
  double receipt_wall_s = 0;    // system clock when the frame's last byte arrived
  double receipt_steady_s = 0;  // steady clock, same instant
};

struct FrameStamp {
  double stamp_s = 0;
  bool from_server = false;  // the server's timestamp header was used
};

// The server's timestamp (X-Timestamp) when present and sane, i.e. within
// [receipt_s - max_age_s, receipt_s + max_ahead_s] of our clock; otherwise receipt_s - latency_s.
// A camera with an unsynchronized clock thus falls back to receipt time instead of stamping frames
// minutes off.
FrameStamp choose_stamp(std::optional<double> server_stamp_s, double receipt_s, double latency_s,
                        double max_age_s = 2.0, double max_ahead_s = 0.5);

// Lets frames through at most at rate_hz (0: all). Keeps phase: a 30 fps stream limited to 10 Hz
// passes every third frame instead of drifting.
class RateLimiter {
 public:
  /// rate_hz <= 0 (the default): every frame passes.
  explicit RateLimiter(double rate_hz = 0) : rate_hz_(rate_hz) {}
  /// Changes the limit (Hz; <= 0: none), keeping the slot already scheduled.
  void set_rate(double rate_hz) { rate_hz_ = rate_hz; }
  /// Whether the frame arriving at now_s (s) passes; after a gap of more than a period the phase restarts.
  bool accept(double now_s);

 private:
  double rate_hz_;
  double next_s_ = -1;
};

// Events (with a size) in the last window_s seconds: rate() in events/s, size_rate() in units/s.
class RateMeter {
 public:
  /// Measures over the last window_s seconds.
  explicit RateMeter(double window_s = 2.0) : window_s_(window_s) {}
  /// Records an event at now_s (s) with its size (e.g. bytes).
  void add(double now_s, double size = 0);
  /// Events per second in the window ending at now_s (count / window_s).
  double rate(double now_s);
  /// Summed sizes per second in the window ending at now_s.
  double size_rate(double now_s);

 private:
  /// Drops the events older than now_s - window_s.
  void expire(double now_s);
  double window_s_;
  std::deque<std::pair<double, double>> events_;
  double size_sum_ = 0;
};

// The share of dropped parts over a sliding window, from cumulative counters: one bad frame a
// minute stays a count in diagnostics, a burst of them turns the status to WARN.
class DropRate {
 public:
  /// window_s: how far back (s) fraction() looks.
  explicit DropRate(double window_s = 10.0) : window_s_(window_s) {}
  // Cumulative totals since start: parts seen (delivered + dropped) and dropped.
  void update(double now_s, uint64_t parts, uint64_t dropped);
  // dropped / parts over the window (0 when no part came in it).
  double fraction() const;

 private:
  struct Sample {
    double t_s;
    uint64_t parts, dropped;
  };
  double window_s_;
  std::deque<Sample> samples_;
};

}  // namespace mcl::ingest
