#include "multicam_localization/motion/startup_alignment.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::motion {

namespace {
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
Eigen::Matrix2d rotation(double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return (Eigen::Matrix2d() << c, -s, s, c).finished();
}
}  // namespace

StartupAlignment::StartupAlignment(int max_fixes, double gate_sigma) : max_fixes_(max_fixes), gate_sigma_(gate_sigma) {
  if (max_fixes < 2) throw std::invalid_argument("StartupAlignment: max_fixes must be >= 2");
  if (!(gate_sigma > 0.0)) throw std::invalid_argument("StartupAlignment: gate_sigma must be > 0");
}

void StartupAlignment::add(const Eigen::Vector2d& map_marker_m, const Eigen::Matrix2d& cov_m2,
                           const Eigen::Vector2d& odom_marker_m) {
  const Eigen::Matrix2d C = 0.5 * (cov_m2 + cov_m2.transpose());
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(C);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return;
  fixes_.push_back({map_marker_m, ldlt.solve(Eigen::Matrix2d::Identity()), odom_marker_m});
  while (static_cast<int>(fixes_.size()) > max_fixes_) fixes_.pop_front();
}

Eigen::Matrix3d StartupAlignment::fit(double yaw_guess, double var_guess, double& yaw, Eigen::Vector2d& marker) const {
  // Unknowns: the rotation and the marker at the newest fix, m = t + R o_newest, so that
  // z_i = m + R (o_i - o_newest): the position stays well defined while the rotation is not.
  const Eigen::Vector2d o_n = fixes_.back().odom;
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  for (int iteration = 0; iteration < 10; ++iteration) {
    N.setZero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    N(0, 0) = 1.0 / var_guess;
    g[0] = wrap(yaw_guess - yaw) / var_guess;
    const Eigen::Matrix2d R = rotation(yaw);
    const Eigen::Matrix2d dR = rotation(yaw + M_PI / 2);  // d R / d yaw
    for (const Fix& f : fixes_) {
      const Eigen::Vector2d lever = f.odom - o_n;
      const Eigen::Vector2d r = f.z - (marker + R * lever);
      Eigen::Matrix<double, 2, 3> J;
      J.col(0) = dR * lever;
      J.rightCols<2>().setIdentity();
      N += J.transpose() * f.information * J;
      g += J.transpose() * f.information * r;
    }
    const Eigen::Vector3d step = N.ldlt().solve(g);
    yaw = wrap(yaw + step[0]);
    marker += step.tail<2>();
    if (step.head<1>().norm() < 1e-9 && step.tail<2>().norm() < 1e-9) break;
  }
  return N.inverse();
}

std::optional<StartupAlignment::Fit> StartupAlignment::solve(double yaw_guess, double var_guess) {
  if (fixes_.empty()) return std::nullopt;
  if (!(var_guess > 0.0)) var_guess = 1e-12;
  for (;;) {
    double yaw = yaw_guess;
    Eigen::Vector2d marker = fixes_.back().z;
    const Eigen::Matrix3d cov = fit(yaw_guess, var_guess, yaw, marker);
    // Leave out the worst fix when it is beyond the gate, and fit again (the newest is kept: it
    // anchors the position; if it is the outlier, the next fix shows it).
    const Eigen::Matrix2d R = rotation(yaw);
    const Eigen::Vector2d o_n = fixes_.back().odom;
    size_t worst = 0;
    double worst_d2 = 0.0;
    for (size_t i = 0; i + 1 < fixes_.size(); ++i) {
      const Eigen::Vector2d r = fixes_[i].z - (marker + R * (fixes_[i].odom - o_n));
      const double d2 = r.dot(fixes_[i].information * r);
      if (d2 > worst_d2) {
        worst_d2 = d2;
        worst = i;
      }
    }
    if (worst_d2 > gate_sigma_ * gate_sigma_) {
      fixes_.erase(fixes_.begin() + static_cast<long>(worst));
      continue;
    }
    Fit out;
    out.yaw_map_odom = yaw;
    out.var_yaw = cov(0, 0);
    out.marker_m = marker;
    out.marker_cov_m2 = cov.bottomRightCorner<2, 2>();
    out.fixes = size();
    for (const Fix& f : fixes_) out.baseline_m = std::max(out.baseline_m, (f.odom - o_n).norm());
    return out;
  }
}

}  // namespace mcl::motion
