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
                                                     const TargetSelector& selector,
                                                     const TriangulationOptions& options, double radius_m,
                                                     TriangulationResult* uncorrected = nullptr);

// Approximate-time synchronizer for N cameras' detections. A group is the earliest pending message
// and every other camera's message within window_s of it; it is released as soon as all cameras
// contributed, or when a message newer than its stamp + max_delay_s arrives (then with the cameras
// that are missing). A message older than the last released group's stamp arrived too late for
// it: stale, discarded and counted.
//
// Cameras that do not expose together (free-running clocks) see a moving target at different
// instants; triangulating those views as one instant puts the fix where no camera saw the target.
// With motion compensation on (the default), every member later than the group's instant is moved
// back to it: each of its observations is interpolated linearly in the image between that camera's
// previous frame (at or before the instant, at most max_gap_s older) and this one, matched by label
// and class to the nearest previous observation. A member that cannot be interpolated (no previous
// frame, a gap, no match) leaves the group and is counted: views of different instants are never
// combined uncompensated. Stamps are first corrected by each camera's time offset (stamp - exposure,
// as the localizer estimates and saves it), so that the instants compared are exposures.
class ObservationSynchronizer {
 public:
  struct Group {
    double stamp_s = 0;                                       // the group's instant: the earliest member's exposure
    std::vector<std::optional<detect::ObservationSet>> sets;  // one slot per camera (at stamp_s when compensated)
    std::vector<double> member_stamps_s;  // each member's own exposure, before compensation (NaN: none)
    int missing = 0;
    int uncompensated = 0;  // members dropped because they could not be moved to stamp_s
  };
  struct Compensation {
    bool enabled = true;
    double tolerance_s = 1e-3;   // members this close to the group's instant are taken as they are
    double max_gap_s = 0.25;     // longest interval to interpolate over (2.5 frames at 10 fps)
    double max_match_px = 80.0;  // farthest an observation moves between a camera's two frames
  };
  ObservationSynchronizer(int cameras, double window_s, double max_delay_s);
  void set_compensation(const Compensation& compensation);
  // Camera `camera`'s stamps are its exposures + offset_s (0 until set).
  void set_time_offset(int camera, double offset_s);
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
  long uncompensated_count() const { return uncompensated_; }

 private:
  std::optional<Group> next_group(bool force);
  // `set` (camera c, later than t_s) moved to t_s from the camera's previous frame; nullopt when it cannot be.
  std::optional<detect::ObservationSet> compensated(int camera, const detect::ObservationSet& set, double t_s) const;
  int cameras_;
  double window_s_, max_delay_s_;
  std::vector<std::deque<detect::ObservationSet>> pending_;
  double newest_s_ = -1e300;
  double last_released_s_ = -1e300;
  long stale_ = 0;
  long missing_ = 0;
  long uncompensated_ = 0;
  Compensation compensation_;
  std::vector<double> offsets_s_;
  std::vector<std::optional<detect::ObservationSet>> previous_;  // each camera's last released frame
};

}  // namespace mcl::geometry
