// Colour-blob detector (the lab method of the source report, section 3.2): a rough HSV range per
// colour class, then a statistical refinement (keep pixels whose hue and saturation lie within z
// standard deviations of the surviving pixels' mean), a minimum area, a circularity test, the
// centroid from image moments, near-duplicates merged. Every blob also gets a 2x2 covariance of its
// centroid (see BlobDetectorParams::edge_sigma_px and centroid_covariance()).
#pragma once

#include "multicam_localization/detect/observation.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mcl::detect {

// One colour class. Ranges are in OpenCV's 8-bit HSV: hue 0..179 (degrees / 2), saturation and
// value 0..255, bounds inclusive. hue_min > hue_max means the range wraps through 0 (reds: e.g.
// hue_min 170, hue_max 10 keeps 170..179 and 0..10).
struct ColourClass {
  int label = 0;
  std::string class_name;
  int hue_min = 0, hue_max = 179;
  int sat_min = 0, sat_max = 255;
  int val_min = 0, val_max = 255;
  // This class's circularity threshold t; < 0 = the detector's circularity_min. Printed floor discs
  // seen from a camera 2 m up are 2:1 to 3:1 ellipses (IoU with the equal-area disc 0.67 to 0.55),
  // while a sphere (the robot's head) stays round from everywhere.
  double circularity_min = -1.0;
  // This class's minimum area (full-resolution px^2); < 0 = the detector's min_area_px2.
  double min_area_px2 = -1.0;
};

// Reads the colour classes of a YAML file in config/blob_classes.yaml's format (a list 'classes' of
// maps: class_name, label, hue/sat/val bounds, optional circularity_min and min_area_px2). Throws std::runtime_error
// naming the file and the class that is wrong.
std::vector<ColourClass> read_colour_classes_file(const std::string& path);

struct BlobDetectorParams {
  std::vector<ColourClass> classes;
  // Refinement: keep pixels with |h - mean_h| <= z sd_h and |s - mean_s| <= z sd_s, statistics taken
  // per connected component of the rough mask (the report took them per user-drawn region, each
  // holding one point: the same thing without the clicking). z <= 0 disables the refinement.
  double z = 2.0;
  double min_area_px2 = 20.0;  // full-resolution px^2, after refinement
  double max_area_px2 = 0.0;   // 0 = no limit
  // Circularity test: the blob is compared with the disc of equal area centred on its centroid;
  // score = |blob & disc| / |blob | disc| (true positives over disc plus false positives), 1 for a
  // perfect disc, ~0.83 for a square, ~0.67 for a 2:1 ellipse. Blobs below t are rejected.
  double circularity_min = 0.75;  // t
  // Sub-pixel centroid from the edge (see README "detect"): each ray from the mask centroid is
  // unmixed into blob colour (any shading) and local background over +-edge_band_px around the
  // mask's edge, so the centroid does not move towards the lit side of a shaded target nor with
  // the JPEG blur. Off: the mask's moments centroid (the report's method, biased by 0.2-0.6 px on
  // the sim's shaded sphere at q10). Blobs whose smallest radius is below ~edge_band_px keep the
  // mask centroid. The band must cover the edge blur: 4 px at full resolution for JPEG q10 (the
  // chroma of a 16x16 macroblock).
  bool edge_refinement = true;
  double edge_band_px = 4.0;
  // Centroids of the same class closer than this (full-res px) are one point: replaced by their mean.
  double merge_distance_px = 4.0;
  // A blob whose colour mask touches the image's (or its ROI's) border is cut off there: its
  // centroid lies inside the true one by up to its radius (2-3 px on the sim's marker half out of
  // view), with a covariance that does not know it. Such blobs are dropped.
  bool reject_truncated = true;
  // Boundary noise of the covariance model (px, full resolution): the per-boundary-pixel jitter that
  // image noise and JPEG artefacts add (to the 1/12 px^2 of pixel quantization of a mask edge).
  // Fitted on rendered discs (test_blob_detector, CovarianceModelWithNoiseAndJpeg: noise sd 3 grey
  // levels, 4:2:0 chroma, radii 6 and 16 px agree): with edge_refinement (the default) q90 0.21,
  // q10 2.7; mask centroids (edge_refinement off or blobs too small for it) raw 0, q90 0.55, q50
  // 1.4, q30 1.75, q10 3.4. Default: q10, the lab's streams.
  double edge_sigma_px = 2.7;
  // Run on a 2x2-averaged image (4x fewer pixels); results are still in full-resolution pixels.
  bool half_resolution = false;
  // Optional regions of interest (full-resolution pixels); empty = the whole image.
  std::vector<cv::Rect> rois;
};

// Throws std::invalid_argument saying which field is wrong.
void validate(const BlobDetectorParams& params);

class BlobDetector {
 public:
  explicit BlobDetector(BlobDetectorParams params);  // validates

  // BGR 8-bit image (CV_8UC3) at full resolution. Returns detector "blob", one Observation per blob:
  // label/class_name of its class, pixel = centroid (full-res px), covariance_px2, score =
  // circularity, area_px2 (full-res). Observations are sorted by label, then by y, then x.
  // Throws std::invalid_argument for an empty or non-BGR image.
  ObservationSet detect(const cv::Mat& bgr) const;

  // The same on an image already reduced by an integer factor (e.g. a 1/2 scaled JPEG decode):
  // pixel (i, j) of `reduced` covers full-resolution pixels [i*f, i*f+f), so its centre is at
  // f*i + (f-1)/2 in full-resolution coordinates. full_size is the original image size.
  ObservationSet detect_reduced(const cv::Mat& reduced_bgr, int factor, cv::Size full_size) const;

  /// The parameters the detector was built with.
  const BlobDetectorParams& params() const { return params_; }

 private:
  BlobDetectorParams params_;
};

// Covariance model of a binary-mask centroid c = (1/A) sum of in-pixels. A boundary displacement
// e(s) (perpendicular, px) moves c by (1/A) * integral (p(s) - c) e(s) ds; with e independent from
// boundary pixel to boundary pixel with variance v = 1/12 (quantization) + edge_sigma^2:
//   Cov(c) = v / A^2 * sum over boundary segments of (m - c)(m - c)^T * length
// (m: segment midpoint). For a disc of radius r this is v / (pi r) on each axis. With quantization
// false (an edge located sub-pixel, not by whole pixels) v = edge_sigma^2.
Eigen::Matrix2d centroid_covariance(const std::vector<cv::Point>& contour, const Eigen::Vector2d& centroid,
                                    double area_px2, double edge_sigma_px, bool quantization = true);

}  // namespace mcl::detect
