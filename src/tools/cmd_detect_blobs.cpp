// mcloc detect-blobs: colour blobs in image files (detect_images.hpp for the output).
#include "detect_images.hpp"

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <yaml-cpp/yaml.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <string>

namespace mcl::tools {
namespace {

cv::Rect parse_roi(const std::string& text) {
  int v[4];
  if (std::sscanf(text.c_str(), "%d,%d,%d,%d", &v[0], &v[1], &v[2], &v[3]) != 4)
    throw UsageError("--roi expects x,y,width,height, got '" + text + "'");
  return {v[0], v[1], v[2], v[3]};
}

int run_blobs(const ParsedArgs& args) {
  mcl::detect::BlobDetectorParams p;
  p.classes = mcl::detect::read_colour_classes_file(args.require("classes"));
  p.z = args.get_double("z", p.z);
  p.circularity_min = args.get_double("t", p.circularity_min);
  p.min_area_px2 = args.get_double("min-area", p.min_area_px2);
  p.max_area_px2 = args.get_double("max-area", p.max_area_px2);
  p.merge_distance_px = args.get_double("merge-distance", p.merge_distance_px);
  p.edge_sigma_px = args.get_double("edge-sigma", p.edge_sigma_px);
  p.half_resolution = args.flag("half");
  p.reject_truncated = !args.flag("keep-truncated");
  for (const auto& r : args.get_all("roi")) p.rois.push_back(parse_roi(r));
  const mcl::detect::BlobDetector detector(p);
  return for_each_image(args, cv::IMREAD_COLOR, [&](const cv::Mat& img) { return detector.detect(img); });
}

MCLOC_COMMAND({"detect-blobs",
               "detect colour blobs (HSV classes, z-sigma refinement, circularity) in images",
               "--classes classes.yaml [--z 2] [--t 0.75] [--min-area px2] [--half] [--keep-truncated] [--roi "
               "x,y,w,h...] [--json] IMAGE...",
               {{"classes", "classes.yaml", "colour classes (config/blob_classes.yaml format)"},
                {"z", "Z", "refinement threshold in standard deviations (0 = off; default 2)"},
                {"t", "T", "circularity threshold (IoU with the equal-area disc; default 0.75)"},
                {"min-area", "PX2", "minimum blob area, full-resolution px^2 (default 20)"},
                {"max-area", "PX2", "maximum blob area (default 0 = none)"},
                {"merge-distance", "PX", "merge same-class centroids closer than this (default 4)"},
                {"edge-sigma", "PX", "boundary noise of the covariance model (default 3.4 = JPEG q10)"},
                {"half", "", "detect at half resolution (results in full-resolution pixels)"},
                {"keep-truncated", "", "keep blobs cut off by the image or ROI border (their centroid is biased)"},
                {"roi", "x,y,w,h", "region of interest (repeatable)", true},
                draw_option()},
               run_blobs});

}  // namespace
}  // namespace mcl::tools
