// Stereo results as ROS messages: stereo_msgs/DisparityImage (REP-118 style) and msg/Avoidance.
#pragma once

#include "multicam_localization/Avoidance.h"
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <sensor_msgs/CameraInfo.h>
#include <std_msgs/Header.h>
#include <stereo_msgs/DisparityImage.h>

namespace mcl::nodelets {

// As stereo_image_proc publishes it: 32FC1 disparities d' = d - (cx_left - cx_right) so that
// Z = f * T / d'; f, T (baseline, m), the valid window, min/max disparity of the search range
// (offset the same way), delta_d = 1/16 px; invalid pixels = min_disparity - 1.
stereo_msgs::DisparityImage to_disparity_image_msg(const std_msgs::Header& header,
                                                   const stereo::DisparityResult& result,
                                                   const stereo::RectifiedGeometry& geometry,
                                                   const stereo::MatcherParams& params);

// Same size, model and K, D, R, P: the same calibration (the header may differ).
bool same_calibration(const sensor_msgs::CameraInfo& a, const sensor_msgs::CameraInfo& b);

multicam_localization::Avoidance to_avoidance_msg(const std_msgs::Header& header,
                                                  const stereo::AvoidanceResult& result);

}  // namespace mcl::nodelets
