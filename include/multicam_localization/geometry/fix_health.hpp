// The triangulator's health, ROS-free: which cameras went quiet, the fix rate between two reports,
// and the one-line summary its diagnostics show. Times in seconds on one clock (ROS time in the
// node); a last-seen time of 0 means never.
#pragma once

#include <string>
#include <vector>

namespace mcl::geometry {

class FixHealth {
 public:
  enum class Level { Ok, Warn, Error };
  struct Report {
    Level level = Level::Error;
    std::string message;
    double rate_hz = 0.0;  // fixes per second since the previous report
    std::string silent;    // silent_cameras() ("" = every camera reports)
  };

  FixHealth(std::vector<std::string> cameras, double silent_after_s, double now_s);
  // Observations from camera arrived at now_s.
  void observed(size_t camera, double now_s);
  // "cam2, cam3": the cameras with no observations for more than silent_after_s, or none yet.
  std::string silent_cameras(double now_s) const;
  // fixes and groups: the totals so far. OK "fixing at R Hz" when there were fixes since the last
  // report (WARN and "... without <silent> (no observations)" when some camera is silent), WARN
  // last_error when there were groups but no fix, ERROR "no detections received from any camera"
  // otherwise. Starts the next window.
  Report report(double now_s, long fixes, long groups, const std::string& last_error);

 private:
  std::vector<std::string> cameras_;
  std::vector<double> last_seen_s_;
  double silent_after_s_;
  double last_report_s_;
  long fixes_at_report_ = 0, groups_at_report_ = 0;
};

}  // namespace mcl::geometry
