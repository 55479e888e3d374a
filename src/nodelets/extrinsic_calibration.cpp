#include "extrinsic_calibration.hpp"

#include "multicam_localization/ros/conversions.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace mcl::nodelets {

ExtrinsicCalibratorOptions extrinsic_calibrator_options_from_params(const ros::NodeHandle& pnh) {
  ExtrinsicCalibratorOptions o;
  if (!pnh.getParam("cameras", o.cameras) || o.cameras.empty()) {
    throw std::invalid_argument("~cameras must list the camera names (their <name>/image_raw and <name>/camera_info)");
  }
  o.method = pnh.param<std::string>("method", o.method);
  const auto& methods = calib::extrinsic_methods();
  if (std::find(methods.begin(), methods.end(), o.method) == methods.end()) {
    throw std::invalid_argument("~method '" + o.method + "' is not one of points, board, tags, all");
  }
  o.reference_file = pnh.param<std::string>("reference_points_file", "");
  o.tags_file = pnh.param<std::string>("tags_file", "");
  auto& in = o.inputs;
  in.tags = calib::default_tag_params();
  in.tags.family = pnh.param<std::string>("tag_family", in.tags.family);
  detect::validate(in.tags);
  in.board_corner_sigma_px = pnh.param("board_corner_sigma_px", in.board_corner_sigma_px);
  in.tag_corner_sigma_px = pnh.param("tag_corner_sigma_px", in.tag_corner_sigma_px);
  o.extrinsics_file = pnh.param<std::string>("extrinsics_file", o.extrinsics_file);
  o.bounds.max_rms_px = pnh.param("max_rms_px", o.bounds.max_rms_px);
  o.bounds.max_centre_sd_m = pnh.param("max_centre_sd_m", o.bounds.max_centre_sd_m);
  o.bounds.max_reference_fit_m = pnh.param("max_reference_fit_m", o.bounds.max_reference_fit_m);
  o.refine_jointly = pnh.param("refine_jointly", o.refine_jointly);
  in.max_numbering_rms_px = pnh.param("max_numbering_rms_px", 3.0);
  in.blobs = calib::default_reference_blob_params();
  std::vector<int> hsv;
  if (pnh.getParam("hsv", hsv)) {
    if (hsv.size() != 6) throw std::invalid_argument("~hsv must be [hmin, hmax, smin, smax, vmin, vmax]");
    in.blobs.classes[0] = {0, "reference", hsv[0], hsv[1], hsv[2], hsv[3], hsv[4], hsv[5]};
  }
  in.blobs.min_area_px2 = pnh.param("min_blob_area_px2", in.blobs.min_area_px2);
  return o;
}

std::vector<geometry_msgs::TransformStamped> to_map_transforms(const std::vector<geometry::RigCamera>& rig,
                                                               const ros::Time& stamp) {
  std::vector<geometry_msgs::TransformStamped> tfs;
  for (const auto& c : rig)
    tfs.push_back(ros_glue::to_transform_stamped_msg(c.view.T_map_camera, stamp, "map", c.frame_id));
  return tfs;
}

void fill_extrinsics_response(const calib::RigCalibration& calibration, const std::string& method, bool refined,
                              const std::vector<std::string>& warnings, const std::string& saved_file,
                              const ros::Time& stamp, multicam_localization::CalibrateExtrinsics::Response& res) {
  const auto& rig = calibration.rig;
  res.transforms = to_map_transforms(rig, stamp);
  for (size_t k = 0; k < rig.size(); ++k) {
    res.camera_names.push_back(rig[k].view.name);
    res.camera_rms_px.push_back(calibration.report[k].rms_px);
    geometry_msgs::Point c;
    c.x = rig[k].view.T_map_camera.translation().x();
    c.y = rig[k].view.T_map_camera.translation().y();
    c.z = rig[k].view.T_map_camera.translation().z();
    res.camera_centers.push_back(c);
    res.camera_centre_sd_m.push_back(calibration.report[k].centre_sd_m);
  }
  res.rms_px = calibration.rms_px();
  res.reference_fit_rms_m = calibration.reference_fit.rms_m;
  res.reference_fit_max_m = calibration.reference_fit.max_m;
  res.warnings = warnings;
  res.success = true;
  char buf[160];
  std::snprintf(buf, sizeof(buf), ", RMS %.3f px (", res.rms_px);
  res.message = "calibrated " + std::to_string(rig.size()) + " camera(s) by " + method +
                (refined ? " + joint refinement" : "") + buf;
  for (size_t k = 0; k < rig.size(); ++k) {
    std::snprintf(buf, sizeof(buf), "%s%s %.3f px, centre sd %.1f mm", k ? "; " : "", rig[k].view.name.c_str(),
                  calibration.report[k].rms_px, calibration.report[k].centre_sd_m * 1e3);
    res.message += buf;
  }
  res.message += ")";
  if (calibration.reference_fit.from_distances) {
    std::snprintf(buf, sizeof(buf), ", distance matrix fit %.1f mm RMS (largest %.1f mm)",
                  calibration.reference_fit.rms_m * 1e3, calibration.reference_fit.max_m * 1e3);
    res.message += buf;
  }
  res.message += "; saved " + saved_file;
  for (const auto& note : calibration.notes) res.message += "; " + note;
  for (const auto& w : warnings) res.message += "; WARNING " + w;
}

}  // namespace mcl::nodelets
