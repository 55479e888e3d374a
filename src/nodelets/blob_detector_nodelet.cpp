// blob_detector nodelet: colour blobs (mcl::detect::BlobDetector) on image_raw -> blobs.
#include "detector_nodelet.hpp"

#include "multicam_localization/BlobDetectorConfig.h"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/ros/detect_params.hpp"

#include <pluginlib/class_list_macros.hpp>

namespace mcl::nodelets {

class BlobDetectorNodelet
    : public ReconfigurableDetectorNodelet<detect::BlobDetector, detect::BlobDetectorParams,
                                           multicam_localization::BlobDetectorConfig> {
  void setup(ros::NodeHandle& nh, ros::NodeHandle& pnh) override {
    detect::BlobDetectorParams p;
    XmlRpc::XmlRpcValue value;
    if (!pnh.getParam("classes", value))
      throw std::runtime_error("blob_detector: ~classes is not set; load config/blob_classes.yaml into it");
    p.classes = ros_glue::colour_classes_from_param(value);
    if (pnh.getParam("rois", value)) p.rois = ros_glue::rois_from_param(value);
    // The detector validates p: a bad config stops here.
    serve_reconfigure(pnh, p, [this](Config& c) { return reconfigured_params(c); });
  }

  detect::BlobDetectorParams reconfigured_params(Config& c) {
    std::lock_guard<std::mutex> lock(mutex_);
    detect::BlobDetectorParams p = detector_->params();
    if (c.class_index >= static_cast<int>(p.classes.size())) c.class_index = static_cast<int>(p.classes.size()) - 1;
    auto& cls = p.classes[c.class_index];
    if (first_ || c.class_index != class_index_) {
      // Show the selected class's range (the YAML's on start) rather than overwrite it.
      c.hue_min = cls.hue_min, c.hue_max = cls.hue_max, c.sat_min = cls.sat_min, c.sat_max = cls.sat_max;
      c.val_min = cls.val_min, c.val_max = cls.val_max;
      class_index_ = c.class_index;
      first_ = false;
    } else {
      cls.hue_min = c.hue_min, cls.hue_max = c.hue_max, cls.sat_min = c.sat_min, cls.sat_max = c.sat_max;
      cls.val_min = c.val_min, cls.val_max = c.val_max;
    }
    p.z = c.z;
    p.circularity_min = c.circularity_min;
    p.min_area_px2 = c.min_area_px2;
    p.max_area_px2 = c.max_area_px2;
    p.merge_distance_px = c.merge_distance_px;
    p.edge_sigma_px = c.edge_sigma_px;
    p.edge_refinement = c.edge_refinement;
    p.reject_truncated = c.reject_truncated;
    p.edge_band_px = c.edge_band_px;
    p.half_resolution = c.half_resolution;
    return p;
  }

  detect::ObservationSet run(const cv::Mat& image, int factor, cv::Size full) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (factor != 1) return detector_->detect_reduced(image, factor, full);
    return detector_->detect(image);
  }

  // On image_raw/compressed in half-resolution mode the 1/2 reduction happens inside the JPEG IDCT.
  int decode_scale() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return detector_->params().half_resolution ? 2 : 1;
  }
  std::string output_topic() const override { return "blobs"; }

  int class_index_ = 0;
  bool first_ = true;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::BlobDetectorNodelet, nodelet::Nodelet)
