#include "stereo_conversions.hpp"

#include <sensor_msgs/image_encodings.h>

#include <cmath>
#include <cstring>

namespace mcl::nodelets {

stereo_msgs::DisparityImage to_disparity_image_msg(const std_msgs::Header& header,
                                                   const stereo::DisparityResult& result,
                                                   const stereo::RectifiedGeometry& geometry,
                                                   const stereo::MatcherParams& params) {
  stereo_msgs::DisparityImage msg;
  msg.header = header;
  const float offset = static_cast<float>(geometry.disparity_offset_px());
  msg.f = static_cast<float>(geometry.fx);
  msg.T = static_cast<float>(geometry.baseline_m);
  msg.min_disparity = static_cast<float>(params.min_disparity) - offset;
  msg.max_disparity = static_cast<float>(params.min_disparity + params.num_disparities - 1) - offset;
  msg.delta_d = 1.0f / 16.0f;
  msg.valid_window.x_offset = static_cast<uint32_t>(result.valid_roi.x);
  msg.valid_window.y_offset = static_cast<uint32_t>(result.valid_roi.y);
  msg.valid_window.width = static_cast<uint32_t>(result.valid_roi.width);
  msg.valid_window.height = static_cast<uint32_t>(result.valid_roi.height);
  auto& img = msg.image;
  img.header = header;
  img.height = static_cast<uint32_t>(result.disparity.rows);
  img.width = static_cast<uint32_t>(result.disparity.cols);
  img.encoding = sensor_msgs::image_encodings::TYPE_32FC1;
  img.is_bigendian = false;
  img.step = img.width * sizeof(float);
  img.data.resize(static_cast<size_t>(img.step) * img.height);
  const float invalid = msg.min_disparity - 1.0f;
  for (int y = 0; y < result.disparity.rows; ++y) {
    const float* in = result.disparity.ptr<float>(y);
    float* out = reinterpret_cast<float*>(&img.data[static_cast<size_t>(y) * img.step]);
    for (int x = 0; x < result.disparity.cols; ++x) out[x] = std::isfinite(in[x]) ? in[x] - offset : invalid;
  }
  return msg;
}

multicam_localization::Avoidance to_avoidance_msg(const std_msgs::Header& header, const stereo::AvoidanceResult& r) {
  multicam_localization::Avoidance msg;
  msg.header = header;
  for (int i = 0; i < 9; ++i) {
    msg.occupancy[i] = r.occupancy[i];
    msg.valid_fraction[i] = r.valid_fraction[i];
    msg.nearest_m[i] = r.nearest_m[i];
  }
  msg.chosen_cell = static_cast<uint8_t>(r.chosen_cell);
  msg.yaw_rad = r.yaw_rad;
  msg.pitch_rad = r.pitch_rad;
  msg.threat = r.threat;
  msg.threat_distance_m = static_cast<float>(r.threat_distance_m);
  return msg;
}

bool same_calibration(const sensor_msgs::CameraInfo& a, const sensor_msgs::CameraInfo& b) {
  return a.width == b.width && a.height == b.height && a.K == b.K && a.D == b.D && a.R == b.R && a.P == b.P &&
         a.distortion_model == b.distortion_model;
}

}  // namespace mcl::nodelets
