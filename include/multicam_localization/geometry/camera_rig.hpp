// The camera rig file (cams.yaml) read by `mcloc triangulate` and written by `mcloc evaluate` and
// the extrinsic calibrator. Detector output to a fix: detect/observation_fix.hpp.
//
// cams.yaml:
//   cameras:
//     - name: cam1                      # matches ObservationSet.camera_name (or frame_id below)
//       frame_id: cam1_optical          # optional, default <name>_optical
//       camera_info: cam1.yaml          # camera_info YAML, relative to this file's folder ...
//       calibration: {...}              # ... or the camera_info YAML content inline (one of the two)
//       T_map_camera:                   # pose of the optical frame in map (tf: map -> cam1_optical)
//         translation: [x, y, z]        # metres
//         rotation: [qx, qy, qz, qw]    # unit quaternion, tf/geometry_msgs order
//       pose_covariance: [36 numbers]   # optional, row-major 6x6, order x y z rx ry rz (see
//                                       # triangulation.hpp); omitted = exact pose
#pragma once

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/triangulation.hpp"

#include <string>
#include <vector>

namespace mcl::geometry {

struct RigCamera {
  camera::CameraCalibration calibration;
  CameraView view;       // view.name = camera name
  std::string frame_id;  // optical frame
};

// Throws std::runtime_error naming the camera and key that is missing or malformed.
std::vector<RigCamera> parse_camera_rig_yaml(const std::string& yaml_text, const std::string& base_dir = ".");
std::vector<RigCamera> read_camera_rig_file(const std::string& path);
// Inline calibrations; written atomically (previous file kept as .bak).
std::string camera_rig_to_yaml(const std::vector<RigCamera>& rig);
void write_camera_rig_file(const std::string& path, const std::vector<RigCamera>& rig);
std::vector<CameraView> views_of(const std::vector<RigCamera>& rig);

}  // namespace mcl::geometry
