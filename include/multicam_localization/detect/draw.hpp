// Draws an ObservationSet onto a BGR image for debug views (nodes' debug_image, mcloc --draw).
#pragma once

#include "multicam_localization/detect/observation.hpp"

#include <opencv2/core.hpp>

namespace mcl::detect {

// Blobs: a circle of the blob's equal-area radius, a cross at the centroid, "name:label";
// checkerboard: the corners joined in canonical order, corner 0 marked; AprilTags: the outline
// (corner 0 marked), the centre and the id. `image` must be CV_8UC3 at the set's resolution.
void draw_observations(cv::Mat& image, const ObservationSet& set);

}  // namespace mcl::detect
