#include "multicam_localization/calib/view_collector.hpp"

#include <opencv2/imgproc.hpp>

namespace mcl::calib {

const char* name_of(FrameVerdict v) {
  switch (v) {
    case FrameVerdict::kAdded:
      return "added";
    case FrameVerdict::kNoBoard:
      return "no_board";
    case FrameVerdict::kBlurred:
      return "blurred";
    case FrameVerdict::kDuplicate:
      return "duplicate";
    case FrameVerdict::kFull:
      return "full";
    case FrameVerdict::kWrongSize:
      return "wrong_size";
  }
  return "?";
}

ViewCollector::ViewCollector(BoardSpec board, IntrinsicOptions options, CollectorOptions collector)
    : board_(board), options_(options), collector_(collector) {
  board_.check();
}

FrameVerdict ViewCollector::add_frame(const cv::Mat& image) {
  const auto corners = find_board_corners(image, board_, true);
  if (!corners) {
    ++progress_.frames;
    ++progress_.no_board;
    return FrameVerdict::kNoBoard;
  }
  const cv::Rect box = cv::boundingRect(*corners) & cv::Rect(0, 0, image.cols, image.rows);
  const double sharpness = box.area() > 16 ? laplacian_variance(image(box)) : -1.0;
  return add_corners(*corners, image.size(), sharpness);
}

FrameVerdict ViewCollector::add_corners(const std::vector<cv::Point2f>& corners, cv::Size image_size,
                                        double sharpness) {
  ++progress_.frames;
  if (size_.area() != 0 && image_size != size_) {
    ++progress_.wrong_size;
    return FrameVerdict::kWrongSize;
  }
  if (static_cast<int>(corners.size()) != board_.corner_count()) {
    ++progress_.no_board;
    return FrameVerdict::kNoBoard;
  }
  if (sharpness >= 0 && sharpness < collector_.min_sharpness) {
    ++progress_.blurred;
    return FrameVerdict::kBlurred;
  }
  if (static_cast<int>(views_.size()) >= collector_.max_views) return FrameVerdict::kFull;
  const ViewParams p = view_params(corners, board_, image_size);
  if (!adds_coverage(p, params_, collector_.min_view_distance)) {
    ++progress_.duplicates;
    return FrameVerdict::kDuplicate;
  }
  size_ = image_size;
  views_.push_back(corners);
  params_.push_back(p);
  ++progress_.added;
  progress_.coverage = coverage_of(params_);
  if (static_cast<int>(views_.size()) >= collector_.estimate_after_views) {
    try {
      IntrinsicOptions quick = options_;
      quick.outlier_factor = 0;
      progress_.rms_estimate_px = calibrate_intrinsics(views_, size_, board_, quick).rms_px;
    } catch (const std::exception&) {
      progress_.rms_estimate_px = std::nan("");
    }
  }
  return FrameVerdict::kAdded;
}

IntrinsicResult ViewCollector::calibrate(const std::string& camera_name) const {
  if (views_.empty()) {
    throw std::invalid_argument("no board views collected yet: show the " + std::to_string(board_.cols) + "x" +
                                std::to_string(board_.rows) +
                                " board to the camera (check ~board if it is never found)");
  }
  return calibrate_intrinsics(views_, size_, board_, options_, camera_name);
}

void ViewCollector::reset() {
  views_.clear();
  params_.clear();
  progress_ = {};
  size_ = {};
}

void ViewCollector::set_options(const IntrinsicOptions& options, const CollectorOptions& collector) {
  options_ = options;
  collector_ = collector;
}

}  // namespace mcl::calib
