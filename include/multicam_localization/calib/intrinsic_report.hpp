// What the intrinsic_calibrator says about a collection and a result, ROS-free: the progress line
// it logs, and why a calibration must not be saved.
#pragma once

#include "multicam_localization/calib/intrinsic.hpp"
#include "multicam_localization/calib/view_collector.hpp"

#include <string>

namespace mcl::calib {

// "N views (F frames, B without board, X blurred, D duplicates), coverage x .. y .. size .. skew ..,
// rms estimate .. px".
std::string describe_progress(const CollectorProgress& p);

// "; <warning>" for each of the result's warnings ("" without any).
std::string warnings_suffix(const IntrinsicResult& result);

// Why the result must not be saved, "" when it may: an RMS above max_rms_px (with what to do and
// the warnings) or a failed focal length check.
std::string intrinsic_rejection(const IntrinsicResult& result, double max_rms_px);

}  // namespace mcl::calib
