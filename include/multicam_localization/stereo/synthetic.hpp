// Exact synthetic rectified stereo pairs for tests and benchmarks: fronto-parallel textured
// rectangles (a background plane, boxes' front faces) seen by an ideal rectified pair, rendered by
// ray casting so the ground-truth disparity is f * B / Z by construction.
#pragma once

#include "multicam_localization/stereo/rectification.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace mcl::stereo {

struct SyntheticRectangle {
  double z_m = 1.0;  // depth of the fronto-parallel face
  // Extent in the left camera frame (x right, y down), metres; an infinite plane by default.
  double x_min_m = -1e9, x_max_m = 1e9, y_min_m = -1e9, y_max_m = 1e9;
};

struct SyntheticPair {
  cv::Mat left, right;  // CV_8UC1
  cv::Mat disparity;    // CV_32F ground truth of the left view (px), 0 where nothing is hit
  cv::Mat depth;        // CV_32F metres, 0 where nothing is hit
};

// The nearest rectangle along each pixel's ray wins. Texture: band-limited random noise fixed to the
// surfaces (seeded), so both views see the same surface pattern. Throws std::invalid_argument when
// the geometry has no baseline.
SyntheticPair render_synthetic_pair(const RectifiedGeometry& geometry, const std::vector<SyntheticRectangle>& scene,
                                    unsigned seed = 1);

}  // namespace mcl::stereo
