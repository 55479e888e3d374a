// The triangulator's health over its observation streams (beside the synchronizer that groups
// them), ROS-free: which cameras went quiet, the fix rate between two reports,
// and the one-line summary its diagnostics show. Times in seconds on one clock (ROS time in the
// node); a last-seen time of 0 means never.
#pragma once

#include <string>
#include <vector>

namespace mcl::detect {

class FixHealth {
 public:
  enum class Level { kOk, kWarn, kError };
  struct Report {
    Level level = Level::kError;
    std::string message;
    double rate_hz = 0.0;  // fixes per second since the previous report
    std::string silent;    // silent_cameras() ("" = every camera reports)
  };

  /// Watches `cameras` (observed()'s `camera` indexes them): silent after silent_after_s without
  /// observations; the first report window starts at now_s.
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

// Why a synchronized group gave no fix, the real cause first. `without_info`: the cameras whose
// observations were dropped for want of a usable camera_info ("cam3" or "cam3 (<why>)");
// `without_tf`: the optical frames with no tf from map_frame (not calibrated yet); fix_error: the
// triangulation's own error. "no fix: " + fix_error when nothing was dropped.
std::string no_fix_reason(const std::vector<std::string>& without_info, const std::vector<std::string>& without_tf,
                          const std::string& map_frame, const std::string& fix_error);

}  // namespace mcl::detect

namespace mcl::detect {

// Whether the fixes combine frames that were not taken at the same time. Two signs, counted over
// the last `window_fixes` fixes tried (fixes, and failed fixes whose cameras disagreed):
//  - stamp spread: the used frames' stamps differ by more than max_stamp_spread_s (the motion
//    between them moves the marker; only visible when the cameras stamp their frames, X-Timestamp);
//  - inconsistent rays: the used observations' chi2 exceeds its 99.9 % quantile (2n - 3 dof, or
//    2n - 2 with a fixed height) or a camera that saw the marker was rejected as an outlier. Frames
//    3-4 apart from free-running cameras stamped on arrival look exactly like this, and so does a
//    failed fix whose cameras disagree (add_disagreement).
// warning() is "" while fewer than warn_fraction of the window's fixes show either sign.
class AsynchronyMonitor {
 public:
  struct Options {
    double max_stamp_spread_s = 0.05;
    double warn_fraction = 0.2;
    int window_fixes = 50;
  };
  /// Monitors with these thresholds.
  explicit AsynchronyMonitor(Options options) : options_(options) {}
  /// Monitors with the default Options.
  AsynchronyMonitor() : AsynchronyMonitor(Options{}) {}
  /// New thresholds; a changed window_fixes restarts the window at the next fix.
  void set_options(const Options& options) { options_ = options; }
  // One fix: the stamps of the frames it used, their number, its chi2, the cameras rejected.
  void add(const std::vector<double>& used_stamps_s, bool fixed_height, double chi2, int rejected_cameras);
  // A fix that failed because the cameras that saw the marker disagree (they were rejected).
  void add_disagreement();
  // The warning with the counts and what to do, or "".
  std::string warning() const;
  long spread_fixes() const { return spread_total_; }  // since start
  long inconsistent_fixes() const { return inconsistent_total_; }
  double last_spread_s() const { return last_spread_s_; }

 private:
  Options options_;
  struct Sign {
    bool spread = false, inconsistent = false;
  };
  /// Records one fix's signs in the totals and the window (cleared when window_fixes changed).
  void push(const Sign& s);
  std::vector<Sign> window_;  // ring buffer of the last window_fixes fixes
  size_t next_ = 0, filled_ = 0;
  long spread_total_ = 0, inconsistent_total_ = 0;
  double last_spread_s_ = 0;
};

// The 99.9 % quantile of chi-square with dof degrees of freedom (bisection on the exact survival
// function).
double chi2_quantile_999(int dof);

}  // namespace mcl::detect
