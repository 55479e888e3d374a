#include "intrinsic_calibration.hpp"

#include "multicam_localization/ros/conversions.hpp"

namespace mcl::nodelets {

IntrinsicCalibratorParams intrinsic_calibrator_params_from_config(
    const multicam_localization::IntrinsicCalibratorConfig& c) {
  IntrinsicCalibratorParams s;
  s.max_rms_px = c.max_rms_px;
  auto& opt = s.options;
  opt.fix_aspect_ratio = c.fix_aspect_ratio;
  opt.zero_tangential = c.zero_tangent_dist;
  opt.fix_principal_point = c.fix_principal_point;
  opt.rational_model = c.rational_model;
  opt.fix_k3 = c.fix_k3;
  opt.fisheye = c.fisheye;
  opt.focal_length_mm = c.focal_length_mm;
  opt.sensor_width_mm = c.sensor_width_mm;
  opt.focal_tolerance_fraction = c.focal_tolerance_fraction;
  opt.min_views = c.min_views;
  opt.outlier_factor = c.outlier_factor;
  opt.outlier_min_rms_px = c.outlier_min_rms_px;
  s.collector.min_view_distance = c.min_view_distance;
  s.collector.min_sharpness = c.min_sharpness;
  s.collector.max_views = c.max_views;
  s.collector.estimate_after_views = c.estimate_after_views;
  return s;
}

diagnostic_msgs::DiagnosticStatus to_progress_msg(const calib::CollectorProgress& p, const std::string& camera_name) {
  diagnostic_msgs::DiagnosticStatus st;
  st.name = "intrinsic_calibrator";
  st.hardware_id = camera_name;
  st.level = p.coverage.good_enough() ? diagnostic_msgs::DiagnosticStatus::OK : diagnostic_msgs::DiagnosticStatus::WARN;
  st.message = p.coverage.good_enough() ? "coverage sufficient: call ~calibrate" : "collecting views";
  const auto kv = [&](const std::string& k, double v) {
    diagnostic_msgs::KeyValue e;
    e.key = k;
    e.value = std::to_string(v);
    st.values.push_back(e);
  };
  kv("views", p.added);
  kv("frames", p.frames);
  kv("no_board", p.no_board);
  kv("blurred", p.blurred);
  kv("duplicates", p.duplicates);
  kv("coverage_x", p.coverage.x);
  kv("coverage_y", p.coverage.y);
  kv("coverage_size", p.coverage.size);
  kv("coverage_skew", p.coverage.skew);
  kv("rms_estimate_px", p.rms_estimate_px);
  return st;
}

void fill_intrinsics_response(const calib::IntrinsicResult& result,
                              multicam_localization::CalibrateIntrinsics::Response& res) {
  res.rms_px = result.rms_px;
  res.views_used = result.used_views.size();
  res.views_rejected = result.rejected_views.size();
  res.per_view_rms_px = result.per_view_rms_px;
  res.coverage_x = result.coverage.x;
  res.coverage_y = result.coverage.y;
  res.coverage_size = result.coverage.size;
  res.coverage_skew = result.coverage.skew;
  res.camera_info = ros_glue::to_camera_info_msg(result.calibration);
}

}  // namespace mcl::nodelets
