// Portable float map (Middlebury's disparity format): "Pf" (grey), width height, scale (negative =
// little-endian), rows bottom to top. Middlebury marks unknown disparities +inf.
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace mcl::stereo {

// disparity: CV_32F; NaN is written as +inf (Middlebury's "invalid"). Atomic write, previous file
// kept as <path>.bak. Throws std::runtime_error on I/O errors.
void write_pfm(const std::string& path, const cv::Mat& disparity);
// Reads a grey PFM (either endianness) into CV_32F, top row first. Throws std::runtime_error
// naming the file and the problem.
cv::Mat read_pfm(const std::string& path);

}  // namespace mcl::stereo

namespace mcl::stereo {

// Ground-truth disparity in pixels as CV_32F with 0 = unknown: an 8- or 16-bit PNG holding pixels
// (Middlebury's "disp" files, opencv-doc's aloeGT.png), or a PFM (+inf = unknown). `scale` resizes
// it (nearest neighbour) and scales the values, for images downsampled by the same factor.
cv::Mat read_ground_truth_disparity(const std::string& path, double scale = 1.0);

}  // namespace mcl::stereo
