// The feedback loop that keeps a ColourTracker on the marker in a running detector: the detector
// remembers, per frame, small crops around the blobs of the tracked class; the gating layer (the
// localizer, which knows which blob it took as the marker) answers per frame with the accepted
// pixel or with none; the answer feeds ColourTracker::accepted (that blob's pixels) or missed().
// So the class follows the light only through blobs the estimator agreed with, never through a
// blob the detector alone liked, and ColourTracker's bounds hold whatever the answers are.
#pragma once

#include "multicam_localization/detect/colour_model.hpp"
#include "multicam_localization/detect/observation.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

namespace mcl::detect {

struct ColourFeedbackCounts {
  uint64_t accepted = 0;   // answers with the marker's pixel: its blob's pixels updated the class
  uint64_t missed = 0;     // answers without a marker
  uint64_t unmatched = 0;  // answers for a frame no longer remembered, or a pixel near no remembered blob
};

class ColourFeedback {
 public:
  /// @param learned the class as configured (ColourTracker's bounds are around it)
  /// @param params the tracker's rate and bounds (ColourTrackerParams)
  /// @param frames_kept how many recent frames wait for their answer (the oldest is forgotten)
  /// @throws std::invalid_argument for bad tracker params or frames_kept < 1
  explicit ColourFeedback(ColourClass learned, ColourTrackerParams params = {}, int frames_kept = 16);

  /// After detecting in `image` (reduced by `factor` from the full resolution the observations'
  /// pixels refer to): keeps crops around the blobs of the tracked class for the frame stamped stamp_s.
  void remember(double stamp_s, const cv::Mat& image, int factor, const ObservationSet& found);

  /// The gating layer's answer for the frame stamped stamp_s: the accepted marker pixel (full
  /// resolution), or none when it took no blob of the class. Returns true when the class changed.
  bool answer(double stamp_s, const std::optional<Eigen::Vector2d>& accepted_px);

  /// The tracked class as it is now.
  const ColourClass& current() const { return tracker_.current(); }
  /// The class as configured.
  const ColourClass& learned() const { return tracker_.learned(); }
  /// What became of the answers so far.
  const ColourFeedbackCounts& counts() const { return counts_; }

 private:
  struct Crop {
    cv::Mat bgr;         // reduced resolution
    cv::Point top_left;  // in the reduced image
    Eigen::Vector2d pixel_full;
  };
  struct Frame {
    double stamp_s = 0;
    int factor = 1;
    std::vector<Crop> crops;
  };
  ColourTracker tracker_;
  int frames_kept_;
  std::deque<Frame> frames_;
  ColourFeedbackCounts counts_;
};

}  // namespace mcl::detect
