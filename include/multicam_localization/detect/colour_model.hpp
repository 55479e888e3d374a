// Colour classes learned from a sample, and tracked per camera as the light changes.
//  - learn_colour_class: the dominant saturated hue inside a region of interest (the marker, drawn
//    around by hand), bounds from its pixel percentiles, value floor low enough for a darker room;
//    negative images (the room without the marker) tighten it where they can and measure what
//    still passes.
//  - ColourTracker: one per camera. Accepted blobs (those the triangulation and gating layer kept)
//    pull the class's value/saturation floors and hue centre towards what the camera sees now;
//    frames without the marker lower the value floor step by step (after a light switched off). Every
//    bound stays inside fixed limits around the learned class, so no sequence of inputs can move
//    it onto another hue (a distractor's).
#pragma once

#include "multicam_localization/detect/blob_detector.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mcl::detect {

struct LearnColourOptions {
  int min_saturation = 60;  // pixels below are background (greys) when looking for the hue
  int min_value = 40;
  int hue_margin = 3;                   // added to the hue percentiles' range on each side
  double value_floor_factor = 0.5;      // val_min = 5th percentile of value x this (a room at half the light)
  double sat_floor_factor = 0.7;        // sat_min = 5th percentile of saturation x this
  double max_negative_fraction = 1e-4;  // tighten while more of the negatives' pixels pass
};

struct LearnedColour {
  ColourClass colour;
  size_t sample_pixels = 0;      // the ROI's pixels of the dominant hue
  double sample_recall = 0;      // of those, the share the final class keeps
  size_t negative_pixels = 0;    // negatives' pixels the final class keeps
  double negative_fraction = 0;  // over all negative pixels
  std::string warning;           // e.g. negatives that share the colour
};

// Throws std::invalid_argument when the image is not BGR8, the ROI is outside it, or it holds no
// saturated colour (fewer than 30 pixels).
LearnedColour learn_colour_class(const cv::Mat& bgr, const cv::Rect& roi, const std::vector<cv::Mat>& negatives,
                                 const std::string& class_name, int label, const LearnColourOptions& options = {});

// The fraction of `bgr`'s pixels (in `roi` if not empty) inside the class's HSV bounds.
double colour_fraction(const cv::Mat& bgr, const ColourClass& colour, const cv::Rect& roi = {});

// config/blob_classes.yaml's format; written atomically (temp, fsync, rename, previous as .bak).
std::string colour_classes_yaml(const std::vector<ColourClass>& classes);
void write_colour_classes_file(const std::string& path, const std::vector<ColourClass>& classes);

struct ColourTrackerParams {
  double rate = 0.3;               // share of the way towards an accepted blob's statistics per update
  int max_hue_shift = 4;           // the hue window's centre stays within this of the learned one
  double min_floor_factor = 0.25;  // val_min never below learned x this ...
  double min_sat_factor = 0.6;     // sat_min never below learned x this (saturation hardly changes with the light) ...
  double max_floor_factor = 1.5;   // ... and neither above learned x this
  double widen_factor = 0.6;       // a frame without the marker multiplies val_min by this
  int misses_before_widening = 1;  // consecutive frames without the marker before widening (one may be a dropout)
  double value_margin = 0.6;       // target val_min = 5th percentile of the blob's value x this
  double sat_margin = 0.7;
};

class ColourTracker {
 public:
  ColourTracker(ColourClass learned, ColourTrackerParams params = {});  // throws std::invalid_argument on bad params

  // A frame in which the gated marker blob is `blob_pixels` (BGR pixels of the blob's mask).
  void accepted(const std::vector<cv::Vec3b>& blob_pixels);
  // A frame in which no blob of this class was accepted (marker unseen or rejected).
  void missed();

  /// The class with the bounds tracked so far.
  const ColourClass& current() const { return current_; }
  /// The learned class the bounds stay around.
  const ColourClass& learned() const { return learned_; }
  /// Centre of the current hue window (OpenCV hue, 0..179, wrapping).
  int hue_centre() const;

 private:
  /// Holds the hue offset and the floors inside the limits around the learned class and updates current_.
  void clamp_to_limits();
  ColourClass learned_, current_;
  ColourTrackerParams params_;
  double hue_offset_ = 0;  // current centre - learned centre (hue units)
  double val_min_ = 0, sat_min_ = 0;
  int misses_ = 0;
};

// The BGR pixels of `bgr` inside the mask of the class around `pixel` (the connected component of
// the class's mask that contains it, or the nearest within radius_px): what ColourTracker::accepted takes.
std::vector<cv::Vec3b> blob_pixels(const cv::Mat& bgr, const ColourClass& colour, const cv::Point& pixel,
                                   int radius_px = 40);

}  // namespace mcl::detect
