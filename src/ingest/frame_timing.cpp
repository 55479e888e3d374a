#include "multicam_localization/ingest/frame_timing.hpp"

#include <cmath>

namespace mcl::ingest {

FrameStamp choose_stamp(std::optional<double> server_stamp_s, double receipt_s, double latency_s, double max_age_s,
                        double max_ahead_s) {
  if (server_stamp_s && std::isfinite(*server_stamp_s) && *server_stamp_s >= receipt_s - max_age_s &&
      *server_stamp_s <= receipt_s + max_ahead_s) {
    return {*server_stamp_s, true};
  }
  return {receipt_s - latency_s, false};
}

bool RateLimiter::accept(double now_s) {
  if (!(rate_hz_ > 0)) return true;
  const double period = 1.0 / rate_hz_;
  if (next_s_ < 0 || now_s + 1e-3 * period >= next_s_) {
    // Advance by whole periods from the last slot; restart the phase after a gap.
    next_s_ = (next_s_ < 0 || now_s - next_s_ > period) ? now_s + period : next_s_ + period;
    return true;
  }
  return false;
}

void RateMeter::add(double now_s, double size) {
  events_.emplace_back(now_s, size);
  size_sum_ += size;
  expire(now_s);
}

void RateMeter::expire(double now_s) {
  while (!events_.empty() && events_.front().first < now_s - window_s_) {
    size_sum_ -= events_.front().second;
    events_.pop_front();
  }
}

double RateMeter::rate(double now_s) {
  expire(now_s);
  return static_cast<double>(events_.size()) / window_s_;
}

double RateMeter::size_rate(double now_s) {
  expire(now_s);
  return size_sum_ / window_s_;
}

void DropRate::update(double now_s, uint64_t parts, uint64_t dropped) {
  samples_.push_back({now_s, parts, dropped});
  // Keep one sample at or before the window's start, so the window spans window_s.
  while (samples_.size() > 2 && samples_[1].t_s <= now_s - window_s_) samples_.pop_front();
}

double DropRate::fraction() const {
  if (samples_.size() < 2) return 0.0;
  const Sample& a = samples_.front();
  const Sample& b = samples_.back();
  if (b.parts <= a.parts) return 0.0;
  return static_cast<double>(b.dropped - a.dropped) / static_cast<double>(b.parts - a.parts);
}

}  // namespace mcl::ingest
