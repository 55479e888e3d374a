// Per-camera time offsets (stamp - exposure) from the parameters a node is given: ~time_offsets_s
// (a map camera -> s) and ~time_offsets_file (the file the localizer saves its estimates to; read
// when it exists). A camera named in the map keeps that value.
#pragma once

#include "multicam_localization/motion/camera_observation.hpp"

#include <ros/node_handle.h>

#include <map>
#include <string>

namespace mcl::ros_glue {

// Throws std::invalid_argument naming the camera when a value is not finite or beyond 10 s, or the
// file is malformed. file_out, when given, receives ~time_offsets_file ("" when unset); saved_out,
// when given, the file's entries for the cameras that start from it, and saved_age_s_out the
// file's age (s since it was written).
std::map<std::string, double> read_time_offset_params(
    const ros::NodeHandle& pnh, std::string* file_out = nullptr,
    std::map<std::string, motion::SavedTimeOffset>* saved_out = nullptr, double* saved_age_s_out = nullptr);

}  // namespace mcl::ros_glue
