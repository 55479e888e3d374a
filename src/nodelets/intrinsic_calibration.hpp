// The intrinsic_calibrator node's ROS side that is not the node itself: its dynamic_reconfigure
// settings (cfg/IntrinsicCalibrator.cfg) as core options, its progress as a DiagnosticStatus, and a
// calibration as the srv/CalibrateIntrinsics answer.
#pragma once

#include "multicam_localization/CalibrateIntrinsics.h"
#include "multicam_localization/IntrinsicCalibratorConfig.h"
#include "multicam_localization/calib/view_collector.hpp"

#include <diagnostic_msgs/DiagnosticStatus.h>

#include <string>

namespace mcl::nodelets {

struct IntrinsicCalibratorParams {
  calib::IntrinsicOptions options;
  calib::CollectorOptions collector;
  double max_rms_px = 1.0;
};
IntrinsicCalibratorParams intrinsic_calibrator_params_from_config(
    const multicam_localization::IntrinsicCalibratorConfig& c);

// name "intrinsic_calibrator", hardware_id camera_name, OK once the coverage is good enough (else
// WARN "collecting views"), the counts and coverage as values.
diagnostic_msgs::DiagnosticStatus to_progress_msg(const calib::CollectorProgress& p, const std::string& camera_name);

// The figures of the answer (RMS, views, per-view RMS, coverage, camera_info); success and message
// are left to the caller.
void fill_intrinsics_response(const calib::IntrinsicResult& result,
                              multicam_localization::CalibrateIntrinsics::Response& res);

}  // namespace mcl::nodelets
