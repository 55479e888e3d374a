// check_pose_request: what the localizer's ~set_pose refuses (x = 1e300, a non-PSD covariance, a
// zero quaternion, a stamp 70 years ahead) and what it accepts.
#include "multicam_localization/motion/pose_request.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using mcl::motion::check_pose_request;
using mcl::motion::PoseRequest;

namespace {

constexpr double kNow = 1.7e9;

PoseRequest good() {
  PoseRequest r;
  r.x_m = 3.2;
  r.y_m = -1.5;
  const double yaw = 0.7;
  r.qz = std::sin(yaw / 2);
  r.qw = std::cos(yaw / 2);
  r.covariance[0] = 0.01;
  r.covariance[7] = 0.01;
  r.covariance[14] = 1e6;  // z, roll, pitch: not estimated
  r.covariance[21] = 1e6;
  r.covariance[28] = 1e6;
  r.covariance[35] = 0.05;
  r.covariance[1] = r.covariance[6] = 0.002;  // x-y correlation
  r.has_stamp = true;
  r.stamp_s = kNow - 0.2;
  return r;
}

std::string check(const PoseRequest& r) { return check_pose_request(r, kNow); }

}  // namespace

TEST(PoseRequest, AGoodRequestPasses) {
  EXPECT_EQ(check(good()), "");
  PoseRequest no_stamp = good();
  no_stamp.has_stamp = false;
  no_stamp.stamp_s = 0;
  EXPECT_EQ(check(no_stamp), "");
}

TEST(PoseRequest, EachBadFieldIsRefusedByName) {
  auto expect_refused = [](const PoseRequest& r, const std::string& named) {
    const std::string message = check(r);
    EXPECT_NE(message.find(named), std::string::npos) << "got '" << message << "'";
  };
  PoseRequest r = good();
  r.x_m = 1e300;
  expect_refused(r, "position.x");
  r = good();
  r.y_m = -1001;
  expect_refused(r, "position.y = -1001");
  r = good();
  r.x_m = std::numeric_limits<double>::quiet_NaN();
  expect_refused(r, "position.x is not finite");
  r = good();
  r.qx = r.qy = r.qz = r.qw = 0;
  expect_refused(r, "norm 0");
  r = good();
  r.qw = 2;
  expect_refused(r, "unit quaternion");
  r = good();
  r.covariance[1] = r.covariance[6] = 0.5;  // |corr| > 1: an indefinite matrix
  expect_refused(r, "positive semi-definite");
  r = good();
  r.covariance[1] = 0.002;
  r.covariance[6] = -0.002;
  expect_refused(r, "not symmetric");
  r = good();
  r.covariance[35] = 0;
  expect_refused(r, "variances of x, y and yaw");
  r = good();
  r.covariance[12] = std::numeric_limits<double>::infinity();
  r.covariance[2] = std::numeric_limits<double>::infinity();
  expect_refused(r, "covariance[2] is not finite");
  r = good();
  r.stamp_s = kNow + 70 * 365.25 * 86400;
  expect_refused(r, "header.stamp");
  r = good();
  r.stamp_s = kNow - 3601;
  expect_refused(r, "header.stamp");
}
