// checkerboard_detector nodelet: chessboard corners (mcl::detect::CheckerboardDetector) -> corners.
#include "detector_nodelet.hpp"

#include "multicam_localization/CheckerboardDetectorConfig.h"
#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <pluginlib/class_list_macros.hpp>

namespace mcl::nodelets {

class CheckerboardDetectorNodelet
    : public ReconfigurableDetectorNodelet<detect::CheckerboardDetector, detect::CheckerboardParams,
                                           multicam_localization::CheckerboardDetectorConfig> {
  void setup(ros::NodeHandle&, ros::NodeHandle& pnh) override {
    serve_reconfigure(pnh, detect::CheckerboardParams{}, [](Config& c) {
      detect::CheckerboardParams p;
      p.cols = c.cols;
      p.rows = c.rows;
      p.detect_max_width_px = c.detect_max_width_px;
      p.fast_check = c.fast_check;
      p.use_sb = c.use_sb;
      p.sb_fallback = c.sb_fallback;
      p.subpix_half_window_px = c.subpix_half_window_px;
      p.corner_variance_px2 = c.corner_variance_px2;
      return p;
    });
  }

  std::string output_topic() const override { return "corners"; }
  std::string wanted_encoding() const override { return sensor_msgs::image_encodings::MONO8; }
};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::CheckerboardDetectorNodelet, nodelet::Nodelet)
