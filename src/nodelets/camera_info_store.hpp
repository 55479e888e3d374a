// A camera driver's camera_info and its set_camera_info service, in place of camera_info_manager:
// the same URLs (file://, package://, ${NAME}; empty: ~/.ros/camera_info/<camera_name>.yaml for
// saving) and the same YAML, but a save is checked first (camera::check_calibration_to_save: a bad
// request is refused with success=false naming the field) and written atomically (temp file, fsync,
// rename, the previous file kept as .bak), so a crash mid-save never leaves a torn or empty file.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"

#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/SetCameraInfo.h>

#include <mutex>
#include <string>

namespace mcl::nodelets {

// The file a camera_info URL names ("" for a URL we cannot resolve). Throws nothing.
std::string camera_info_url_path(const std::string& url, const std::string& camera_name);

class CameraInfoStore {
 public:
  // Loads `url` (logs an error and stays uncalibrated when it cannot) and advertises
  // <nh>/set_camera_info.
  CameraInfoStore(ros::NodeHandle nh, const std::string& camera_name, const std::string& url);

  sensor_msgs::CameraInfo get() const;  // thread-safe; all zeros while uncalibrated
  bool calibrated() const;              // a calibration was loaded or saved (K[0] != 0)
  // Why camera_info_url did not load ("" when it did, or when no URL was given).
  const std::string& load_error() const { return load_error_; }
  // Checks, saves, then publishes `info` from now on. false with `message` saying why otherwise
  // (nothing changes).
  bool set(const sensor_msgs::CameraInfo& info, std::string& message);

 private:
  bool on_set(sensor_msgs::SetCameraInfo::Request& request, sensor_msgs::SetCameraInfo::Response& response);

  std::string camera_name_, path_, load_error_;
  mutable std::mutex mutex_;
  sensor_msgs::CameraInfo info_;
  ros::ServiceServer service_;
};

}  // namespace mcl::nodelets
