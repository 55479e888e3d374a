// The extrinsic_calibrator node's ROS side that is not the node itself: its private parameters as
// an options struct, the calibrated rig as tf (map -> <camera>_optical) and as the
// srv/CalibrateExtrinsics answer.
#pragma once

#include "multicam_localization/CalibrateExtrinsics.h"
#include "multicam_localization/calib/extrinsic_rig.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <ros/node_handle.h>

#include <string>
#include <vector>

namespace mcl::nodelets {

struct ExtrinsicCalibratorOptions {
  std::vector<std::string> cameras;                 // ~cameras (their <name>/image_raw and <name>/camera_info)
  std::string method = "all";                       // ~method: points, board, tags or all
  std::string reference_file;                       // ~reference_points_file
  std::string tags_file;                            // ~tags_file ("" = only the reference file's tags)
  std::string extrinsics_file = "extrinsics.yaml";  // ~extrinsics_file
  calib::CalibrationBounds bounds;                  // ~max_rms_px, ~max_centre_sd_m, ~max_reference_fit_m
  bool refine_jointly = true;                       // ~refine_jointly: when cameras share targets
  calib::ExtrinsicInputs inputs;  // ~tag_family, ~*_sigma_px, ~max_numbering_rms_px, ~hsv, ~min_blob_area_px2
};
// Throws std::invalid_argument saying which parameter is wrong.
ExtrinsicCalibratorOptions extrinsic_calibrator_options_from_params(const ros::NodeHandle& pnh);

// map -> frame_id of every rig camera, stamped `stamp`.
std::vector<geometry_msgs::TransformStamped> to_map_transforms(const std::vector<geometry::RigCamera>& rig,
                                                               const ros::Time& stamp);

// The successful answer: every camera's name, RMS, transform, centre and centre sd, the combined
// RMS, the reference fit, the warnings, and the message "calibrated N camera(s) by <method>[ +
// joint refinement], RMS <x> px (<camera> <rms> px, centre sd <sd> mm; ...), reference fit <r> mm;
// saved <file>[; <note>]...[; WARNING <warning>]...".
void fill_extrinsics_response(const calib::RigCalibration& calibration, const std::string& method, bool refined,
                              const std::vector<std::string>& warnings, const std::string& saved_file,
                              const ros::Time& stamp, multicam_localization::CalibrateExtrinsics::Response& res);

}  // namespace mcl::nodelets
