// Nodelet form of mjpeg_camera (same class as the node): in a nodelet manager the decoded
// 1280x720 bgr8 frames reach consumers as shared pointers, without serialization.
#include "multicam_localization/ros/mjpeg_camera.hpp"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

namespace mcl::nodelets {

class MjpegCameraNodelet : public nodelet::Nodelet {
  void onInit() override { camera_ = std::make_unique<ros_glue::MjpegCamera>(getNodeHandle(), getPrivateNodeHandle()); }
  std::unique_ptr<ros_glue::MjpegCamera> camera_;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::MjpegCameraNodelet, nodelet::Nodelet)
