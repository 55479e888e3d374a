// Helpers shared by fusion_filter.cpp (history) and fusion_filter_model.cpp (maths); not installed.
#pragma once

#include "multicam_localization/motion/diff_drive_odometry.hpp"

#include <Eigen/Core>

namespace mcl::motion::detail {

// a (+) alpha * (a^-1 b), componentwise on the relative pose: fine for the short gaps between
// odometry samples.
inline Pose2D interpolate(const Pose2D& a, const Pose2D& b, double alpha) {
  const Pose2D d = relative(a, b);
  return compose(a, Pose2D{alpha * d.x, alpha * d.y, alpha * d.yaw});
}

// The wheel travels (left, right) behind a body-frame step of the odometry: their mean is the
// chord's length and their difference over the axle the heading change, to first order.
inline Eigen::Vector2d wheel_travels_m(const Pose2D& step, double axle_m) {
  return {step.x - 0.5 * axle_m * step.yaw, step.x + 0.5 * axle_m * step.yaw};
}

}  // namespace mcl::motion::detail
