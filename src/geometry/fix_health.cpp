#include "multicam_localization/geometry/fix_health.hpp"

#include <utility>

namespace mcl::geometry {

FixHealth::FixHealth(std::vector<std::string> cameras, double silent_after_s, double now_s)
    : cameras_(std::move(cameras)), last_seen_s_(cameras_.size(), 0.0), silent_after_s_(silent_after_s),
      last_report_s_(now_s) {}

void FixHealth::observed(size_t camera, double now_s) {
  if (camera < last_seen_s_.size()) last_seen_s_[camera] = now_s;
}

std::string FixHealth::silent_cameras(double now_s) const {
  std::string silent;
  for (size_t i = 0; i < cameras_.size(); ++i)
    if (last_seen_s_[i] == 0.0 || now_s - last_seen_s_[i] > silent_after_s_)
      silent += (silent.empty() ? "" : ", ") + cameras_[i];
  return silent;
}

FixHealth::Report FixHealth::report(double now_s, long fixes, long groups, const std::string& last_error) {
  Report r;
  const double dt = now_s - last_report_s_;
  r.rate_hz = dt > 0 ? (fixes - fixes_at_report_) / dt : 0.0;
  r.silent = silent_cameras(now_s);
  if (fixes > fixes_at_report_ && !r.silent.empty()) {
    r.level = Level::Warn;
    r.message = "fixing at " + std::to_string(r.rate_hz) + " Hz without " + r.silent + " (no observations)";
  } else if (fixes > fixes_at_report_) {
    r.level = Level::Ok;
    r.message = "fixing at " + std::to_string(r.rate_hz) + " Hz";
  } else if (groups > groups_at_report_) {
    r.level = Level::Warn;
    r.message = last_error;
  } else {
    r.level = Level::Error;
    r.message = "no detections received from any camera";
  }
  fixes_at_report_ = fixes;
  groups_at_report_ = groups;
  last_report_s_ = now_s;
  return r;
}

}  // namespace mcl::geometry
