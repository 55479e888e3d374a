// apriltag_detector nodelet: AprilTags (mcl::detect::AprilTagDetector on libapriltag) -> tags.
// With ~tag_size_m > 0 and camera_info, each tag's pose is also broadcast on tf as
// <camera optical frame> -> tag_<id> (the frame libapriltag and apriltag_ros use).
#include "detector_nodelet.hpp"

#include "multicam_localization/AprilTagDetectorConfig.h"
#include "multicam_localization/detect/apriltag_detector.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/transform_broadcaster.h>
#include <pluginlib/class_list_macros.hpp>

#include <optional>

namespace mcl::nodelets {

class AprilTagDetectorNodelet : public ReconfigurableDetectorNodelet<detect::AprilTagDetector, detect::AprilTagParams,
                                                                     multicam_localization::AprilTagDetectorConfig> {
  void setup(ros::NodeHandle& nh, ros::NodeHandle& pnh) override {
    pnh.param("tag_size_m", tag_size_m_, 0.0);
    if (tag_size_m_ > 0) {
      info_sub_ = nh.subscribe("camera_info", 1, &AprilTagDetectorNodelet::on_info, this);
      tf_ = std::make_unique<tf2_ros::TransformBroadcaster>();
    }
    serve_reconfigure(pnh, detect::AprilTagParams{}, [](Config& c) {
      detect::AprilTagParams p;
      p.family = c.family;
      p.decimate = c.decimate;
      p.blur_sigma = c.blur_sigma;
      p.threads = c.threads;
      p.refine_edges = c.refine_edges;
      p.decode_sharpening = c.decode_sharpening;
      p.max_bits_corrected = c.max_bits_corrected;
      p.min_decision_margin = c.min_decision_margin;
      p.corner_sigma_px = c.corner_sigma_px;
      p.small_tag_pass = c.small_tag_pass;
      p.small_tag_min_px = c.small_tag_min_px;
      p.small_tag_max_px = c.small_tag_max_px;
      return p;
    });
  }

  void on_info(const sensor_msgs::CameraInfoConstPtr& msg) {
    try {
      const auto calib = ros_glue::from_camera_info_msg(*msg);
      std::lock_guard<std::mutex> lock(mutex_);
      camera_ = calib.pinhole();
    } catch (const std::exception& e) {
      NODELET_WARN_THROTTLE(10.0, "%s: camera_info unusable, no tag poses: %s", getName().c_str(), e.what());
    }
  }

  void published(const detect::ObservationSet& set, const std_msgs::Header& header, const cv::Mat&, int) override {
    std::optional<camera::PinholeCamera> camera;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      camera = camera_;
    }
    if (!tf_ || !camera || set.observations.empty()) return;
    for (const auto& pose : detect::estimate_tag_poses(set, *camera, tag_size_m_)) {
      tf_->sendTransform(ros_glue::to_transform_stamped_msg(pose.T_camera_tag, header.stamp, set.frame_id,
                                                            "tag_" + std::to_string(pose.id)));
    }
  }

  std::string output_topic() const override { return "tags"; }
  std::string wanted_encoding() const override { return sensor_msgs::image_encodings::MONO8; }

  double tag_size_m_ = 0;
  ros::Subscriber info_sub_;
  std::optional<camera::PinholeCamera> camera_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::AprilTagDetectorNodelet, nodelet::Nodelet)
