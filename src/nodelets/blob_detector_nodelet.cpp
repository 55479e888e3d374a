// blob_detector nodelet: colour blobs (mcl::detect::BlobDetector) on image_raw -> blobs. With
// ~track_class, that class follows the light through the localizer's answers on marker_accepted
// (mcl::detect::ColourFeedback).
#include "detector_nodelet.hpp"

#include "multicam_localization/BlobDetectorConfig.h"
#include "multicam_localization/LearnColour.h"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/colour_feedback.hpp"
#include "multicam_localization/detect/colour_model.hpp"
#include "multicam_localization/ros/detect_params.hpp"

#include <pluginlib/class_list_macros.hpp>

#include <algorithm>
#include <chrono>
#include <memory>

namespace mcl::nodelets {

class BlobDetectorNodelet : public ReconfigurableDetectorNodelet<detect::BlobDetector, detect::BlobDetectorParams,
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
    pnh.param<std::string>("classes_file", classes_file_, "");
    learn_srv_ = pnh.advertiseService("learn_colour", &BlobDetectorNodelet::on_learn_colour, this);
    pnh.param<std::string>("track_class", track_class_, "");
    if (!track_class_.empty()) {
      if (tracked_index(p) < 0) {
        std::string names;
        for (const auto& c : p.classes) names += (names.empty() ? "" : ", ") + c.class_name;
        throw std::invalid_argument("~track_class '" + track_class_ + "' names no class in ~classes (" + names + ")");
      }
      feedback_ = std::make_unique<detect::ColourFeedback>(p.classes[tracked_index(p)]);
      answer_sub_ = nh.subscribe("marker_accepted", 20, &BlobDetectorNodelet::on_answer, this);
    }
  }

  int tracked_index(const detect::BlobDetectorParams& p) const {
    for (size_t i = 0; i < p.classes.size(); ++i)
      if (p.classes[i].class_name == track_class_) return static_cast<int>(i);
    return -1;
  }

  // A configured change of the tracked class (reconfigure, ~learn_colour) restarts its tracking
  // from the new class. Called with mutex_ held.
  void restart_tracking(const detect::BlobDetectorParams& p) {
    const int i = tracked_index(p);
    if (!feedback_ || i < 0) return;
    std::lock_guard<std::mutex> lock(feedback_mutex_);
    feedback_ = std::make_unique<detect::ColourFeedback>(p.classes[i]);
  }

  void on_answer(const multicam_localization::ObservationsConstPtr& msg) {
    std::optional<Eigen::Vector2d> accepted;
    for (const auto& o : msg->observations)
      if (o.class_name == track_class_) accepted = Eigen::Vector2d(o.x_px, o.y_px);
    {
      std::lock_guard<std::mutex> lock(feedback_mutex_);
      if (!feedback_->answer(msg->header.stamp.toSec(), accepted)) return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    detect::BlobDetectorParams p = detector_->params();
    const int i = tracked_index(p);
    if (i < 0) return;
    {
      std::lock_guard<std::mutex> feedback_lock(feedback_mutex_);
      p.classes[i] = feedback_->current();
    }
    try {
      detector_ = std::make_unique<detect::BlobDetector>(p);
    } catch (const std::exception& e) {  // the tracker keeps the class valid; kept for safety
      NODELET_WARN_THROTTLE(10.0, "%s: tracked class refused: %s", getName().c_str(), e.what());
    }
  }

  void published(const detect::ObservationSet& set, const std_msgs::Header& header, const cv::Mat& image,
                 int factor) override {
    if (!feedback_) return;
    std::lock_guard<std::mutex> lock(feedback_mutex_);
    feedback_->remember(header.stamp.toSec(), image, factor, set);
  }

  void add_diagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat) const override {
    if (!feedback_) return;
    std::lock_guard<std::mutex> lock(feedback_mutex_);
    const auto& c = feedback_->current();
    stat.add("tracked_class", track_class_);
    stat.add("tracked_hue", std::to_string(c.hue_min) + ".." + std::to_string(c.hue_max));
    stat.add("tracked_sat_min", c.sat_min);
    stat.add("tracked_val_min", c.val_min);
    stat.add("tracked_val_min_learned", feedback_->learned().val_min);
    stat.add("answers_accepted", feedback_->counts().accepted);
    stat.add("answers_missed", feedback_->counts().missed);
    stat.add("answers_unmatched", feedback_->counts().unmatched);
  }

  bool on_learn_colour(multicam_localization::LearnColour::Request& req,
                       multicam_localization::LearnColour::Response& res) {
    cv::Mat image;
    {
      std::lock_guard<std::mutex> lock(last_mutex_);
      image = last_image_;
    }
    res.success = false;
    if (image.empty()) {
      res.message =
          "no full-resolution image received yet (or only half-resolution ones): wait for image_raw, "
          "with half_resolution off";
      return true;
    }
    if (req.class_name.empty()) {
      res.message = "class_name is empty: name the class (e.g. head)";
      return true;
    }
    const std::string path = req.classes_file.empty() ? classes_file_ : req.classes_file;
    try {
      std::lock_guard<std::mutex> lock(mutex_);
      detect::BlobDetectorParams p = detector_->params();
      int label = -1;
      for (const auto& c : p.classes) label = c.class_name == req.class_name ? c.label : label;
      if (label < 0)
        for (const auto& c : p.classes) label = std::max(label, c.label + 1);
      auto learned = detect::learn_colour_class(image, cv::Rect(req.roi_x, req.roi_y, req.roi_width, req.roi_height),
                                                {}, req.class_name, std::max(label, 0));
      bool replaced = false;
      for (auto& c : p.classes)
        if (c.class_name == req.class_name) {
          learned.colour.circularity_min = c.circularity_min;
          learned.colour.min_area_px2 = c.min_area_px2;
          c = learned.colour;
          replaced = true;
        }
      if (!replaced) p.classes.push_back(learned.colour);
      auto detector = std::make_unique<detect::BlobDetector>(p);  // validates before anything changes
      if (!path.empty()) detect::write_colour_classes_file(path, p.classes);
      detector_ = std::move(detector);
      if (req.class_name == track_class_) restart_tracking(p);
      const auto& c = learned.colour;
      res.message = "class " + c.class_name + (replaced ? " replaced" : " added") + ": hue " +
                    std::to_string(c.hue_min) + ".." + std::to_string(c.hue_max) +
                    ", sat >= " + std::to_string(c.sat_min) + ", val >= " + std::to_string(c.val_min) + " from " +
                    std::to_string(learned.sample_pixels) + " pixels" +
                    (path.empty() ? " (not written: no classes_file)" : ", written to " + path);
      res.success = true;
    } catch (const std::exception& e) {
      res.message = std::string("nothing changed: ") + e.what();
    }
    return true;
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
      const bool edited = cls.hue_min != c.hue_min || cls.hue_max != c.hue_max || cls.sat_min != c.sat_min ||
                          cls.sat_max != c.sat_max || cls.val_min != c.val_min || cls.val_max != c.val_max;
      cls.hue_min = c.hue_min, cls.hue_max = c.hue_max, cls.sat_min = c.sat_min, cls.sat_max = c.sat_max;
      cls.val_min = c.val_min, cls.val_max = c.val_max;
      if (edited && cls.class_name == track_class_) restart_tracking(p);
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
    if (factor == 1) {
      // Kept for ~learn_colour, copied at most twice a second (the image may share the message's buffer).
      const auto now = std::chrono::steady_clock::now();
      std::lock_guard<std::mutex> lock(last_mutex_);
      if (last_image_.empty() || now - last_copy_ > std::chrono::milliseconds(500)) {
        image.copyTo(last_image_);
        last_copy_ = now;
      }
    }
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
  std::string classes_file_;
  ros::ServiceServer learn_srv_;
  std::mutex last_mutex_;
  cv::Mat last_image_;
  std::chrono::steady_clock::time_point last_copy_;
  std::string track_class_;
  mutable std::mutex feedback_mutex_;  // taken after mutex_ when both are held
  std::unique_ptr<detect::ColourFeedback> feedback_;
  ros::Subscriber answer_sub_;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::BlobDetectorNodelet, nodelet::Nodelet)
