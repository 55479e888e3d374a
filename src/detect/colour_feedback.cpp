#include "multicam_localization/detect/colour_feedback.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

namespace mcl::detect {
namespace {

constexpr int kCropRadiusFullPx = 40;       // blob_pixels' search radius, at full resolution
constexpr double kStampToleranceS = 1e-6;   // both sides carry the image's header stamp
constexpr double kMatchDistanceFullPx = 3;  // the answer names one of the blobs this detector sent

bool same_class(const ColourClass& a, const ColourClass& b) {
  return std::tie(a.hue_min, a.hue_max, a.sat_min, a.sat_max, a.val_min, a.val_max) ==
         std::tie(b.hue_min, b.hue_max, b.sat_min, b.sat_max, b.val_min, b.val_max);
}

}  // namespace

ColourFeedback::ColourFeedback(ColourClass learned, ColourTrackerParams params, int frames_kept)
    : tracker_(std::move(learned), params), frames_kept_(frames_kept) {
  if (frames_kept < 1) throw std::invalid_argument("colour feedback: frames_kept must be >= 1");
}

void ColourFeedback::remember(double stamp_s, const cv::Mat& image, int factor, const ObservationSet& found) {
  Frame frame{stamp_s, std::max(1, factor), {}};
  const int radius = std::max(4, kCropRadiusFullPx / frame.factor);
  const cv::Rect bounds(0, 0, image.cols, image.rows);
  for (const auto& o : found.observations) {
    if (o.class_name != tracker_.learned().class_name) continue;
    const cv::Point centre(static_cast<int>(std::lround(o.pixel.x() / frame.factor)),
                           static_cast<int>(std::lround(o.pixel.y() / frame.factor)));
    const cv::Rect box = cv::Rect(centre.x - radius, centre.y - radius, 2 * radius + 1, 2 * radius + 1) & bounds;
    if (box.area() <= 0) continue;
    frame.crops.push_back({image(box).clone(), box.tl(), o.pixel});
  }
  frames_.push_back(std::move(frame));
  while (static_cast<int>(frames_.size()) > frames_kept_) frames_.pop_front();
}

bool ColourFeedback::answer(double stamp_s, const std::optional<Eigen::Vector2d>& accepted_px) {
  const auto frame = std::find_if(frames_.begin(), frames_.end(),
                                  [&](const Frame& f) { return std::abs(f.stamp_s - stamp_s) < kStampToleranceS; });
  if (frame == frames_.end()) {
    ++counts_.unmatched;
    return false;
  }
  const ColourClass before = tracker_.current();
  const Frame f = std::move(*frame);
  frames_.erase(frame);  // one answer per frame
  if (!accepted_px) {
    tracker_.missed();
    ++counts_.missed;
    return !same_class(before, tracker_.current());
  }
  const auto crop = std::find_if(f.crops.rbegin(), f.crops.rend(), [&](const Crop& c) {
    return (c.pixel_full - *accepted_px).norm() < kMatchDistanceFullPx;
  });
  if (crop == f.crops.rend()) {
    ++counts_.unmatched;
    return false;
  }
  const cv::Point local(static_cast<int>(std::lround(accepted_px->x() / f.factor)) - crop->top_left.x,
                        static_cast<int>(std::lround(accepted_px->y() / f.factor)) - crop->top_left.y);
  tracker_.accepted(blob_pixels(crop->bgr, tracker_.current(), local, std::max(crop->bgr.cols, crop->bgr.rows)));
  ++counts_.accepted;
  return !same_class(before, tracker_.current());
}

}  // namespace mcl::detect
