// A rig calibration as the extrinsic_calibrator node assembles it: the chosen cameras, each one's
// solution (extrinsic_pipeline.hpp) as a rig camera and a report line, the optional joint
// refinement, and the combined RMS. ROS-free; the node adds the images, tf and the service.
#pragma once

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <optional>
#include <string>
#include <vector>

namespace mcl::calib {

// The reference points file and, when tags_file is not empty, the tags of tags_file added to its
// tags. Throws std::runtime_error "reference points file '<path>': <why>" or "tags file '<path>': <why>".
ReferencePoints read_reference_and_tags(const std::string& reference_file, const std::string& tags_file);

// Indices into `configured` of the cameras named in `requested`, in configured order (all of
// them when `requested` is empty); nullopt when a requested name is not configured (or repeated).
std::optional<std::vector<size_t>> select_cameras(const std::vector<std::string>& configured,
                                                  const std::vector<std::string>& requested);

// Bounds of an acceptable calibration (the extrinsic_calibrator's ~max_rms_px, ~max_centre_sd_m,
// ~max_reference_fit_m).
struct CalibrationBounds {
  double max_rms_px = 2.0;
  // A camera whose centre is this uncertain moves fixes by about as much: 6 colour blobs alone
  // leave cameras 4-5 m away 5-20 mm off in a quality-10 JPEG (extrinsic_pipeline.hpp).
  double max_centre_sd_m = 0.01;
  double max_reference_fit_m = 0.005;  // RMS residual of the measured distance matrix
};

struct RigCalibration {
  std::vector<geometry::RigCamera> rig;
  std::vector<ExtrinsicReport> report;    // report[k] goes with rig[k]
  std::vector<CameraSolution> solutions;  // solutions[k] too
  std::vector<std::string> notes;         // "<camera>: <note>" for every solution note
  ReferenceFitReport reference_fit;       // of the reference file the solutions used

  // Adds a solved camera (view name, optical frame, calibration, pose and pose covariance). The
  // calibration's camera_name becomes `name` when it has none (camera_info messages carry none).
  void add(const std::string& name, const std::string& frame_id, const camera::CameraCalibration& calib,
           CameraSolution solution);
  // True when some target point (same map coordinates) is used by two or more cameras: the case
  // the joint refinement is on for by default.
  bool cameras_share_targets() const;
  // The first camera whose RMS exceeds bounds.max_rms_px, as a refusal with what to do; "" if none.
  std::string rms_problem(const CalibrationBounds& bounds) const;
  // Warnings, each with what to do: a camera centre sd over bounds.max_centre_sd_m, or a distance
  // matrix fitting worse than bounds.max_reference_fit_m.
  std::vector<std::string> quality_warnings(const CalibrationBounds& bounds) const;
  // Every camera in one bundle adjustment over the same fixed targets (refine_solutions_jointly):
  // replaces each pose and RMS, and appends "+joint" to each method. Throws like it.
  void refine_jointly(const BaOptions& options = {});
  // RMS over all the points of all the cameras (0 when there is none).
  double rms_px() const;
};

}  // namespace mcl::calib
