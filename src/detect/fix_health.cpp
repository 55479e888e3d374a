#include "multicam_localization/detect/fix_health.hpp"

#include <utility>

namespace mcl::detect {

FixHealth::FixHealth(std::vector<std::string> cameras, double silent_after_s, double now_s)
    : cameras_(std::move(cameras)),
      last_seen_s_(cameras_.size(), 0.0),
      silent_after_s_(silent_after_s),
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
    r.level = Level::kWarn;
    r.message = "fixing at " + std::to_string(r.rate_hz) + " Hz without " + r.silent + " (no observations)";
  } else if (fixes > fixes_at_report_) {
    r.level = Level::kOk;
    r.message = "fixing at " + std::to_string(r.rate_hz) + " Hz";
  } else if (groups > groups_at_report_) {
    r.level = Level::kWarn;
    r.message = last_error;
  } else {
    r.level = Level::kError;
    r.message = "no detections received from any camera";
  }
  fixes_at_report_ = fixes;
  groups_at_report_ = groups;
  last_report_s_ = now_s;
  return r;
}

namespace {
std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}
}  // namespace

std::string no_fix_reason(const std::vector<std::string>& without_info, const std::vector<std::string>& without_tf,
                          const std::string& map_frame, const std::string& fix_error) {
  std::string out = "no fix: ";
  if (!without_tf.empty()) {
    out += "no tf " + map_frame + " -> " + joined(without_tf) +
           " (the cameras are not calibrated yet: rosservice call /extrinsic_calibrator/calibrate \"{}\","
           " or start the extrinsic_calibrator with a saved extrinsics file)";
  }
  if (!without_info.empty()) {
    out += std::string(without_tf.empty() ? "" : "; ") + "no usable camera_info from " + joined(without_info) +
           " (is its mjpeg_camera running, and does its camera_info_url load?)";
  }
  if (without_tf.empty() && without_info.empty()) return out + fix_error;
  return out + "; so: " + fix_error;
}

}  // namespace mcl::detect

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mcl::detect {

namespace {
// P(X > x) for chi-square with dof degrees of freedom, exactly: Q(x; 1) = erfc(sqrt(x / 2)),
// Q(x; 2) = exp(-x / 2), Q(x; k + 2) = Q(x; k) + (x / 2)^(k / 2) exp(-x / 2) / Gamma(k / 2 + 1).
double chi2_survival(double x, int dof) {
  double q = dof % 2 ? std::erfc(std::sqrt(x / 2.0)) : std::exp(-x / 2.0);
  for (int k = dof % 2 ? 1 : 2; k + 2 <= dof; k += 2)
    q += std::exp((k / 2.0) * std::log(x / 2.0) - x / 2.0 - std::lgamma(k / 2.0 + 1.0));
  return q;
}
}  // namespace

double chi2_quantile_999(int dof) {
  if (dof <= 0) return 0.0;
  double lo = 0.0, hi = 10.0 * dof + 50.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi2_survival(mid, dof) > 1e-3 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void AsynchronyMonitor::add(const std::vector<double>& stamps, bool fixed_height, double chi2, int rejected) {
  Sign s;
  if (stamps.size() >= 2) {
    const auto [lo, hi] = std::minmax_element(stamps.begin(), stamps.end());
    last_spread_s_ = *hi - *lo;
    s.spread = last_spread_s_ > options_.max_stamp_spread_s;
  }
  const int dof = 2 * static_cast<int>(stamps.size()) - (fixed_height ? 2 : 3);
  s.inconsistent = rejected > 0 || (dof > 0 && chi2 > chi2_quantile_999(dof));
  push(s);
}

void AsynchronyMonitor::add_disagreement() {
  Sign s;
  s.inconsistent = true;
  push(s);
}

void AsynchronyMonitor::push(const Sign& s) {
  spread_total_ += s.spread;
  inconsistent_total_ += s.inconsistent;
  const size_t n = static_cast<size_t>(std::max(1, options_.window_fixes));
  if (window_.size() != n) window_.assign(n, Sign{}), next_ = 0, filled_ = 0;
  window_[next_] = s;
  next_ = (next_ + 1) % n;
  filled_ = std::min(filled_ + 1, n);
}

std::string AsynchronyMonitor::warning() const {
  if (filled_ == 0) return "";
  size_t spread = 0, inconsistent = 0;
  for (size_t k = 0; k < filled_; ++k) {
    const auto& s = window_[(next_ + window_.size() - 1 - k) % window_.size()];
    spread += s.spread, inconsistent += s.inconsistent;
  }
  const double limit = options_.warn_fraction * static_cast<double>(filled_);
  char buf[400];
  if (static_cast<double>(spread) > limit) {
    std::snprintf(buf, sizeof(buf),
                  "cameras out of step: %zu of the last %zu fixes tried combine frames stamped more than %.3f s apart"
                  " (~max_stamp_spread_s): the marker moves between them; lower window_s or synchronize the cameras",
                  spread, filled_, options_.max_stamp_spread_s);
    return buf;
  }
  if (static_cast<double>(inconsistent) > limit) {
    std::snprintf(
        buf, sizeof(buf),
        "cameras out of step?: in %zu of the last %zu fixes tried the cameras' rays disagree beyond their noise"
        " (a camera rejected, or chi2 over its 99.9 %% quantile): frames taken at different times look like"
        " this; stamp frames at capture (X-Timestamp) or synchronize the cameras, else check the extrinsics",
        inconsistent, filled_);
    return buf;
  }
  return "";
}

}  // namespace mcl::detect
