// The camera rig file (cams.yaml) read by `mcloc triangulate` and written by `mcloc evaluate`, and
// the glue from detector output (ObservationSet) to a triangulated fix, shared by mcloc and the
// triangulator node.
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
#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/geometry/triangulation.hpp"

#include <deque>
#include <optional>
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

// Which detections are the target: empty class_name / no label = any.
struct TargetSelector {
  std::string class_name;
  std::optional<int> label;
  bool matches(const detect::Observation& o) const;
};

// Index of the rig camera an ObservationSet comes from (camera_name, else frame_id); -1 if none.
int find_camera(const std::vector<RigCamera>& rig, const detect::ObservationSet& set);

// One fix from one synchronized group: sets[i] belongs to views[i] (nullopt = no message from that
// camera). Candidates matching the selector are collected per camera; a camera with several is
// resolved by associate(). Detection covariances are used as given (zero = options' default).
TriangulationResult fix_from_observation_sets(const std::vector<CameraView>& views,
                                              const std::vector<std::optional<detect::ObservationSet>>& sets,
                                              const TargetSelector& selector, const TriangulationOptions& options);

// The same for a spherical target of radius_m (the robot's coloured head): a first fix, then every
// candidate's centroid moved by -sphere_centroid_offset_px at that estimate (its blob is the
// ellipse whose centre is pushed outwards from the projected centre), and the fix again. With
// radius_m <= 0 or no first fix, the plain fix. `uncorrected`, when given, receives the first fix.
TriangulationResult fix_sphere_from_observation_sets(const std::vector<CameraView>& views,
                                                     const std::vector<std::optional<detect::ObservationSet>>& sets,
                                                     const TargetSelector& selector, const TriangulationOptions& options,
                                                     double radius_m, TriangulationResult* uncorrected = nullptr);

// Approximate-time synchronizer for N cameras' detections. A group is the earliest pending message
// and every other camera's message within window_s of it; it is released as soon as all cameras
// contributed, or when a message newer than its stamp + max_delay_s arrives (then with the cameras
// that are missing). A message older than the last released group's stamp arrived too late for
// it: stale, discarded and counted.
class ObservationSynchronizer {
 public:
  struct Group {
    double stamp_s = 0;  // stamp of the earliest member
    std::vector<std::optional<detect::ObservationSet>> sets;  // one slot per camera
    int missing = 0;
  };
  ObservationSynchronizer(int cameras, double window_s, double max_delay_s);
  // Returns false (and counts it) when the message is stale or the camera index is invalid.
  bool push(int camera, const detect::ObservationSet& set);
  // Groups that are complete or timed out, oldest first.
  std::vector<Group> pop_ready();
  // Everything pending, as partial groups (end of an offline run).
  std::vector<Group> flush();
  // New timing for the groups still to be formed (runtime reconfiguration); pending messages stay.
  // Throws std::invalid_argument like the constructor.
  void set_timing(double window_s, double max_delay_s);
  long stale_count() const { return stale_; }
  long missing_count() const { return missing_; }  // camera slots empty in released groups

 private:
  std::optional<Group> next_group(bool force);
  int cameras_;
  double window_s_, max_delay_s_;
  std::vector<std::deque<detect::ObservationSet>> pending_;
  double newest_s_ = -1e300;
  double last_released_s_ = -1e300;
  long stale_ = 0;
  long missing_ = 0;
};

}  // namespace mcl::geometry
