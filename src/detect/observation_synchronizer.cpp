#include "multicam_localization/detect/observation_synchronizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mcl::detect {

ObservationSynchronizer::ObservationSynchronizer(int cameras, double window_s, double max_delay_s)
    : cameras_(cameras),
      window_s_(window_s),
      max_delay_s_(max_delay_s),
      pending_(std::max(0, cameras)),
      offsets_s_(std::max(0, cameras), 0.0),
      previous_(std::max(0, cameras)) {
  if (cameras <= 0) throw std::invalid_argument("ObservationSynchronizer needs at least one camera");
  if (!(window_s >= 0) || !(max_delay_s >= 0))
    throw std::invalid_argument("ObservationSynchronizer: window_s and max_delay_s must be >= 0");
}

void ObservationSynchronizer::set_timing(double window_s, double max_delay_s) {
  if (!(window_s >= 0) || !(max_delay_s >= 0))
    throw std::invalid_argument("ObservationSynchronizer: window_s and max_delay_s must be >= 0");
  window_s_ = window_s;
  max_delay_s_ = max_delay_s;
}

void ObservationSynchronizer::set_compensation(const Compensation& c) {
  if (!(c.tolerance_s >= 0.0) || !(c.max_gap_s > 0.0) || !(c.max_match_px > 0.0))
    throw std::invalid_argument(
        "ObservationSynchronizer: compensation needs tolerance_s >= 0, max_gap_s > 0, max_match_px > 0");
  compensation_ = c;
}

void ObservationSynchronizer::set_time_offset(int camera, double offset_s) {
  if (camera < 0 || camera >= cameras_ || !std::isfinite(offset_s) || std::abs(offset_s) > 10.0)
    throw std::invalid_argument("ObservationSynchronizer: time offset of camera " + std::to_string(camera) +
                                " must be finite and within 10 s");
  offsets_s_[camera] = offset_s;
}

bool ObservationSynchronizer::push(int camera, const ObservationSet& set_in) {
  if (camera < 0 || camera >= cameras_ || !std::isfinite(set_in.stamp_s)) {
    ++stale_;
    return false;
  }
  ObservationSet set = set_in;
  set.stamp_s -= offsets_s_[camera];  // the exposure
  if (set.stamp_s < last_released_s_) {
    ++stale_;
    return false;
  }
  auto& q = pending_[camera];
  // Keep each camera's queue sorted (messages of one camera normally arrive in order).
  auto it = std::upper_bound(q.begin(), q.end(), set.stamp_s,
                             [](double s, const ObservationSet& m) { return s < m.stamp_s; });
  q.insert(it, set);
  newest_s_ = std::max(newest_s_, set.stamp_s);
  return true;
}

std::optional<ObservationSet> ObservationSynchronizer::compensated(int camera, const ObservationSet& set,
                                                                   double t_s) const {
  const auto& prev = previous_[camera];
  if (!prev || prev->stamp_s > t_s || set.stamp_s - prev->stamp_s > compensation_.max_gap_s ||
      !(set.stamp_s > prev->stamp_s))
    return std::nullopt;
  const double a = (t_s - prev->stamp_s) / (set.stamp_s - prev->stamp_s);  // 0 at prev, 1 at set
  ObservationSet out = set;
  out.stamp_s = t_s;
  out.observations.clear();
  for (const auto& o : set.observations) {
    const Observation* match = nullptr;
    double best = compensation_.max_match_px;
    for (const auto& p : prev->observations) {
      if (p.label != o.label || p.class_name != o.class_name) continue;
      const double d = (p.pixel - o.pixel).norm();
      if (d <= best) best = d, match = &p;
    }
    if (!match) continue;
    Observation moved = o;
    moved.pixel = (1.0 - a) * match->pixel + a * o.pixel;
    // Independent detections: their weights squared (zero stays zero: "unknown, use the default").
    if (!o.covariance_px2.isZero() && !match->covariance_px2.isZero())
      moved.covariance_px2 = (1.0 - a) * (1.0 - a) * match->covariance_px2 + a * a * o.covariance_px2;
    moved.corners.clear();  // a point target: corners are not interpolated
    out.observations.push_back(moved);
  }
  if (out.observations.empty() && !set.observations.empty()) return std::nullopt;
  return out;
}

std::optional<ObservationSynchronizer::Group> ObservationSynchronizer::next_group(bool force) {
  double pivot = 1e300;
  for (const auto& q : pending_)
    if (!q.empty()) pivot = std::min(pivot, q.front().stamp_s);
  if (pivot == 1e300) return std::nullopt;
  Group g;
  g.stamp_s = pivot;
  g.sets.resize(cameras_);
  int present = 0;
  for (int c = 0; c < cameras_; ++c)
    if (!pending_[c].empty() && pending_[c].front().stamp_s <= pivot + window_s_) ++present;
  if (present < cameras_ && !force && newest_s_ <= pivot + max_delay_s_) return std::nullopt;
  g.member_stamps_s.assign(cameras_, std::numeric_limits<double>::quiet_NaN());
  for (int c = 0; c < cameras_; ++c) {
    if (!pending_[c].empty() && pending_[c].front().stamp_s <= pivot + window_s_) {
      const ObservationSet set = pending_[c].front();
      pending_[c].pop_front();
      g.member_stamps_s[c] = set.stamp_s;
      if (!compensation_.enabled || set.stamp_s - pivot <= compensation_.tolerance_s) {
        g.sets[c] = set;
      } else if (auto moved = compensated(c, set, pivot)) {
        g.sets[c] = std::move(*moved);
      } else {
        ++g.uncompensated;
      }
      previous_[c] = set;
    } else {
      ++g.missing;
    }
  }
  missing_ += g.missing;
  uncompensated_ += g.uncompensated;
  last_released_s_ = std::max(last_released_s_, pivot);
  return g;
}

std::vector<ObservationSynchronizer::Group> ObservationSynchronizer::pop_ready() {
  std::vector<Group> out;
  while (auto g = next_group(false)) out.push_back(std::move(*g));
  return out;
}

std::vector<ObservationSynchronizer::Group> ObservationSynchronizer::flush() {
  std::vector<Group> out;
  while (auto g = next_group(true)) out.push_back(std::move(*g));
  return out;
}

}  // namespace mcl::detect
