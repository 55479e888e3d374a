// The checks a pose given from outside (the localizer's ~set_pose, /initialpose) must pass before
// it replaces the filter's state: a typo or a zeroed message must be refused, not fused.
#pragma once

#include <array>
#include <string>

namespace mcl::motion {

struct PoseRequest {
  double x_m = 0, y_m = 0, z_m = 0;
  double qx = 0, qy = 0, qz = 0, qw = 1;  // orientation quaternion (x, y, z, w)
  std::array<double, 36> covariance{};    // 6x6 row-major (x, y, z, roll, pitch, yaw), as ROS sends it
  bool has_stamp = false;                 // false: "now" (a zero stamp)
  double stamp_s = 0;
};

struct PoseRequestLimits {
  double max_abs_xy_m = 1000.0;        // |x|, |y| beyond this: not a place in any lab's map
  double max_stamp_offset_s = 3600.0;  // stamp further than this from now: a wrong clock
  double quaternion_norm_tolerance = 1e-3;
};

// "" when the request is acceptable, else the field and what is wrong with it: non-finite values,
// |x| or |y| beyond the limit, a quaternion whose norm is not 1 (zero included), a covariance that
// is not symmetric positive semi-definite or lacks positive x, y, yaw variances, a stamp too far
// from now_s.
std::string check_pose_request(const PoseRequest& request, double now_s, const PoseRequestLimits& limits = {});

}  // namespace mcl::motion
