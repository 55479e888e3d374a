// Nodelet form of stereo_avoidance: zero-copy images from a camera driver in the same manager.
#include "multicam_localization/ros/stereo_avoidance.hpp"

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

namespace mcl::nodelets {

class StereoAvoidanceNodelet : public nodelet::Nodelet {
  void onInit() override {
    node_ = std::make_unique<ros_glue::StereoAvoidance>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<ros_glue::StereoAvoidance> node_;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::StereoAvoidanceNodelet, nodelet::Nodelet)
