// checkerboard_detector nodelet: chessboard corners (mcl::detect::CheckerboardDetector) -> corners.
#include "detector_nodelet.hpp"

#include "multicam_localization/CheckerboardDetectorConfig.h"
#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <dynamic_reconfigure/server.h>
#include <pluginlib/class_list_macros.hpp>

namespace mcl::nodelets {

class CheckerboardDetectorNodelet : public DetectorNodelet {
  using Config = multicam_localization::CheckerboardDetectorConfig;

  void setup(ros::NodeHandle&, ros::NodeHandle& pnh) override {
    detector_ = std::make_unique<detect::CheckerboardDetector>(detect::CheckerboardParams{});
    server_ = std::make_unique<dynamic_reconfigure::Server<Config>>(server_mutex_, pnh);
    server_->setCallback([this](Config& c, uint32_t) {
      detect::CheckerboardParams p;
      p.cols = c.cols;
      p.rows = c.rows;
      p.detect_max_width_px = c.detect_max_width_px;
      p.fast_check = c.fast_check;
      p.use_sb = c.use_sb;
      p.sb_fallback = c.sb_fallback;
      p.subpix_half_window_px = c.subpix_half_window_px;
      p.corner_variance_px2 = c.corner_variance_px2;
      std::lock_guard<std::mutex> lock(mutex_);
      try {
        detector_ = std::make_unique<detect::CheckerboardDetector>(p);
      } catch (const std::exception& e) {
        NODELET_ERROR("%s: reconfiguration refused, previous settings kept: %s", getName().c_str(), e.what());
      }
    });
  }

  detect::ObservationSet run(const cv::Mat& image, int, cv::Size) override {
    std::lock_guard<std::mutex> lock(mutex_);
    return detector_->detect(image);
  }
  std::string output_topic() const override { return "corners"; }
  std::string wanted_encoding() const override { return sensor_msgs::image_encodings::MONO8; }

  std::mutex mutex_;
  std::unique_ptr<detect::CheckerboardDetector> detector_;
  boost::recursive_mutex server_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<Config>> server_;
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::CheckerboardDetectorNodelet, nodelet::Nodelet)
