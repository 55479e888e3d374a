// The localizer's camera input: per camera, its marker observations (msg/Observations), its
// camera_info and tf map -> its optical frame, handed to FusionFilter::add_camera_observation at
// each frame's own stamp. Also the per-camera diagnostics (time offset, jitter, gate counts) and
// the time offsets saved beside the extrinsics.
#pragma once

#include "multicam_localization/Observations.h"
#include "multicam_localization/motion/fusion_filter.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace mcl::nodelets {

struct LocalizerCameraOptions {
  std::vector<std::string> cameras;  // ~cameras: empty = no camera input (fixes only)
  std::string observations_topic = "blobs";
  std::string class_name = "head";
  std::string map_frame = "map";
  double marker_radius_m = 0.0;                  // > 0: the marker is a sphere (its centroid offset is modelled)
  double default_pixel_sigma_px = 1.0;           // for observations without a covariance
  std::map<std::string, double> time_offsets_s;  // ~time_offsets_s: {camera: seconds}, start values
  double time_offset_std_s = 0.1;
  // Cameras that start from ~time_offsets_file (motion::warm_started: the saved offset, its std
  // grown by the clock drift over saved_age_s, the saved stamp jitter), and the file's age.
  std::map<std::string, motion::SavedTimeOffset> saved_time_offsets;
  double saved_age_s = -1.0;      // < 0: unknown (the saved std then says nothing)
  std::string time_offsets_file;  // "" = do not save; written atomically every 10 s and at exit
  bool save_time_offsets = true;  // false: time_offsets_file is only read (a replay from a lab's file)
  // Answer each camera's frames on <camera>/marker_accepted (the blob taken as the marker, or none),
  // which a blob_detector with ~track_class follows the light with.
  bool publish_accepted = true;
};

// Reads the options above from the private namespace; throws std::invalid_argument naming the
// parameter and its valid range.
LocalizerCameraOptions read_localizer_camera_options(const ros::NodeHandle& pnh);

class LocalizerCameras {
 public:
  // `on_accepted` is called after every observation the filter accepted (the node publishes then).
  LocalizerCameras(ros::NodeHandle& nh, const LocalizerCameraOptions& options, motion::FusionFilter& filter,
                   std::function<void()> on_accepted);
  ~LocalizerCameras();
  bool enabled() const { return !options_.cameras.empty(); }
  double accepted_rate_hz(double now_wall_s);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) const;
  // Writes time_offsets_file (no-op when unset); returns "" or what went wrong.
  std::string save_time_offsets() const;

 private:
  struct Camera {
    std::string name;
    ros::Subscriber info_sub, observations_sub;
    ros::Publisher accepted_pub;
    sensor_msgs::CameraInfo info;
    bool has_info = false;
    bool has_tf = false;
    ros::WallTime last_tf_lookup;
    int index = -1;  // in the filter
    uint64_t without_info = 0, without_tf = 0, without_marker = 0;
    std::string frame_id;
  };
  void on_observations(Camera& camera, const multicam_localization::Observations& msg);
  bool refresh_model(Camera& camera, const std::string& frame_id);
  // The answer to a frame: `accepted` (the marker as the filter took it) or none (no candidate of
  // the class, or the gate rejected it).
  void answer(Camera& camera, const multicam_localization::Observations& frame,
              const multicam_localization::Observation* accepted);

  LocalizerCameraOptions options_;
  motion::FusionFilter& filter_;
  std::function<void()> on_accepted_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  std::vector<std::unique_ptr<Camera>> cameras_;
  std::deque<double> accepted_times_;
  ros::WallTimer save_timer_;
};

}  // namespace mcl::nodelets
