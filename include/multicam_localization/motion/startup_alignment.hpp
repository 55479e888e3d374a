// The filter's start before the yaw is known. A marker point gives no yaw, and an EKF cannot
// linearize its way out of a large yaw error. So until the motion fixes the yaw, every fix so far is
// fitted to the odometry's marker track: the rigid 2D transform map <- odom (rotation, translation)
// minimizing sum_i (z_i - (t + R o_i))^T C_i^-1 (z_i - (t + R o_i)), by Gauss-Newton, with a weak
// prior on the rotation. The fit's marker position at the newest fix starts the filter, so every
// view seen so far counts (views from several cameras cross), not the newest single view alone;
// the rotation, with the odometry's yaw, is the yaw once the track is long enough.
#pragma once

#include <Eigen/Core>

#include <deque>
#include <optional>

namespace mcl::motion {

class StartupAlignment {
 public:
  struct Fit {
    double yaw_map_odom = 0.0;  // rad
    double var_yaw = 0.0;       // rad^2
    Eigen::Vector2d marker_m;   // the marker in map at the newest fix
    Eigen::Matrix2d marker_cov_m2;
    double baseline_m = 0.0;  // the odometry's marker track length spanned by the fixes (max distance from the newest)
    int fixes = 0;
  };

  // max_fixes: the oldest are dropped beyond it (a robot standing still keeps adding fixes);
  // gate_sigma: a fix whose residual is beyond this many sigma of the fit is left out of it.
  explicit StartupAlignment(int max_fixes = 300, double gate_sigma = 4.0);

  void reset() { fixes_.clear(); }
  // A marker fix in map (x, y, covariance) with the odometry's marker position (odom frame) at the
  // fix's time.
  void add(const Eigen::Vector2d& map_marker_m, const Eigen::Matrix2d& cov_m2, const Eigen::Vector2d& odom_marker_m);
  // The fit, with yaw_guess +- sqrt(var_guess) as the rotation's prior; nullopt before any fix.
  // Fixes the fit leaves beyond the gate are dropped for good (outliers).
  std::optional<Fit> solve(double yaw_guess, double var_guess);
  int size() const { return static_cast<int>(fixes_.size()); }

 private:
  struct Fix {
    Eigen::Vector2d z;
    Eigen::Matrix2d information;  // C^-1
    Eigen::Vector2d odom;
  };
  // Gauss-Newton on (rotation, marker at the newest fix); returns the normal matrix's inverse.
  Eigen::Matrix3d fit(double yaw_guess, double var_guess, double& yaw, Eigen::Vector2d& marker) const;
  std::deque<Fix> fixes_;
  int max_fixes_;
  double gate_sigma_;
};

}  // namespace mcl::motion
