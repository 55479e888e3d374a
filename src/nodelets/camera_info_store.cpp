#include "camera_info_store.hpp"

#include "multicam_localization/ros/conversions.hpp"

#include <ros/package.h>

#include <cstdlib>
#include <filesystem>

namespace mcl::nodelets {

std::string camera_info_url_path(const std::string& url, const std::string& camera_name) {
  std::string u = url;
  for (size_t at; (at = u.find("${NAME}")) != std::string::npos;) u.replace(at, 7, camera_name);
  if (u.empty()) {
    const char* home = std::getenv("HOME");
    return std::string(home ? home : ".") + "/.ros/camera_info/" + camera_name + ".yaml";
  }
  if (u.rfind("file://", 0) == 0) return u.substr(7);
  if (u.rfind("package://", 0) == 0) {
    const std::string rest = u.substr(10);
    const size_t slash = rest.find('/');
    if (slash == std::string::npos) return "";
    const std::string package = ros::package::getPath(rest.substr(0, slash));
    return package.empty() ? "" : package + rest.substr(slash);
  }
  return "";
}

CameraInfoStore::CameraInfoStore(ros::NodeHandle nh, const std::string& camera_name, const std::string& url)
    : camera_name_(camera_name), path_(camera_info_url_path(url, camera_name)) {
  if (path_.empty()) {
    load_error_ = "not a file:// or package:// URL of an installed package";
    ROS_ERROR(
        "%s: camera_info_url '%s' is not a file:// or package:// URL of an installed package; publishing an "
        "uncalibrated camera_info, and set_camera_info will refuse to save",
        camera_name_.c_str(), url.c_str());
  } else if (!url.empty()) {
    try {
      info_ = ros_glue::to_camera_info_msg(camera::read_camera_info_file(path_));
    } catch (const std::exception& e) {
      load_error_ = e.what();
      ROS_ERROR("%s: cannot load camera_info_url '%s': %s; publishing an uncalibrated camera_info",
                camera_name_.c_str(), url.c_str(), e.what());
    }
  }
  service_ = nh.advertiseService("set_camera_info", &CameraInfoStore::on_set, this);
}

sensor_msgs::CameraInfo CameraInfoStore::get() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return info_;
}

bool CameraInfoStore::calibrated() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return info_.K[0] != 0.0;
}

bool CameraInfoStore::set(const sensor_msgs::CameraInfo& info, std::string& message) {
  camera::CameraCalibration calib = ros_glue::camera_info_fields(info);
  calib.camera_name = camera_name_;
  if (const std::string problem = camera::check_calibration_to_save(calib); !problem.empty()) {
    message = "refused, nothing saved: " + problem;
    return false;
  }
  if (path_.empty()) {
    message = "refused: camera_info_url does not name a file to save to (use file:///path/cam.yaml)";
    return false;
  }
  try {
    std::filesystem::create_directories(std::filesystem::path(path_).parent_path());
    camera::write_camera_info_file(path_, calib);
  } catch (const std::exception& e) {
    message = std::string("cannot save: ") + e.what();
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    info_ = ros_glue::to_camera_info_msg(calib);
  }
  message = "saved " + path_ + " (previous version kept as " + path_ + ".bak)";
  return true;
}

bool CameraInfoStore::on_set(sensor_msgs::SetCameraInfo::Request& request,
                             sensor_msgs::SetCameraInfo::Response& response) {
  response.success = set(request.camera_info, response.status_message);
  if (response.success) {
    ROS_INFO("%s: set_camera_info: %s", camera_name_.c_str(), response.status_message.c_str());
  } else {
    ROS_WARN("%s: set_camera_info %s", camera_name_.c_str(), response.status_message.c_str());
  }
  return true;
}

}  // namespace mcl::nodelets
