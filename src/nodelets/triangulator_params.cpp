#include "triangulator_params.hpp"

#include "multicam_localization/ros/param_checks.hpp"

#include <stdexcept>

namespace mcl::nodelets {

TriangulatorParams triangulator_params_from_config(const multicam_localization::TriangulatorConfig& c,
                                                   const geometry::TriangulationOptions& base) {
  if (c.subset != "all" && c.subset != "best-pair") {
    throw std::invalid_argument("~subset must be 'all' or 'best-pair', got '" + c.subset + "': previous settings kept");
  }
  if (const std::string bad = ros_glue::non_finite_field(c); !bad.empty()) {
    throw std::invalid_argument("~" + bad + " must be a finite number: previous settings kept");
  }
  if (c.min_cameras < 2)
    throw std::invalid_argument("~min_cameras must be >= 2 (two rays make a fix): previous settings kept");
  TriangulatorParams s;
  auto& o = s.options;
  o = base;
  o.min_cameras = c.min_cameras;
  o.gate_chi2 = c.gate_chi2;
  o.max_reprojection_error_px = c.max_reprojection_error_px;
  o.default_pixel_sigma_px = c.default_pixel_sigma_px;
  o.ransac = c.ransac;
  o.use_pose_covariance = c.use_pose_covariance;
  o.subset =
      c.subset == "best-pair" ? geometry::SubsetPolicy::kBestPredictedPair : geometry::SubsetPolicy::kAllWeighted;
  o.fixed_height_m.reset();
  if (c.fixed_height) o.fixed_height_m = c.fixed_height_m;
  s.fixed_height_variance_m2 = c.fixed_height_sigma_m * c.fixed_height_sigma_m;
  s.marker_radius_m = c.marker_radius_m;
  s.height_gate_m = c.height_gate_m;
  s.window_s = c.window_s;
  s.max_delay_s = c.max_delay_s;
  return s;
}

}  // namespace mcl::nodelets
