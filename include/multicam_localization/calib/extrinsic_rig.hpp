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

struct RigCalibration {
  std::vector<geometry::RigCamera> rig;
  std::vector<ExtrinsicReport> report;     // report[k] goes with rig[k]
  std::vector<CameraSolution> solutions;   // solutions[k] too
  std::vector<std::string> notes;          // "<camera>: <note>" for every solution note

  // Adds a solved camera (view name, optical frame, calibration, pose and pose covariance).
  void add(const std::string& name, const std::string& frame_id, const camera::CameraCalibration& calib,
           CameraSolution solution);
  // Every camera in one bundle adjustment over the same fixed targets (refine_solutions_jointly):
  // replaces each pose and RMS, and appends "+joint" to each method. Throws like it.
  void refine_jointly(const BaOptions& options = {});
  // RMS over all the points of all the cameras (0 when there is none).
  double rms_px() const;
};

}  // namespace mcl::calib
