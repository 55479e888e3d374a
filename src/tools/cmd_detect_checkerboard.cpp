// mcloc detect-checkerboard: chessboard inner corners in image files (detect_images.hpp for the output).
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

int run_checkerboard(const ParsedArgs& args) {
  mcl::detect::CheckerboardParams p;
  p.cols = static_cast<int>(args.get_int("cols", p.cols));
  p.rows = static_cast<int>(args.get_int("rows", p.rows));
  p.detect_max_width_px = static_cast<int>(args.get_int("max-width", p.detect_max_width_px));
  p.fast_check = !args.flag("no-fast-check");
  p.use_sb = args.flag("sb");
  p.sb_fallback = !args.flag("no-sb-fallback");
  const mcl::detect::CheckerboardDetector detector(p);
  return for_each_image(args, cv::IMREAD_GRAYSCALE, [&](const cv::Mat& img) { return detector.detect(img); });
}

MCLOC_COMMAND(
    {"detect-checkerboard",
     "detect a chessboard's inner corners (canonical order) in images",
     "[--cols 9] [--rows 6] [--max-width 640] [--no-fast-check] [--sb] [--json] IMAGE...",
     {{"cols", "N", "inner corners per row (default 9)"},
      {"rows", "N", "inner corners per column (default 6)"},
      {"max-width", "PX", "coarse search on a copy at most this wide (default 640, 0 = full size)"},
      {"no-fast-check", "", "disable CALIB_CB_FAST_CHECK"},
      {"sb", "", "use cv::findChessboardCornersSB"},
      {"no-sb-fallback", "",
       "no findChessboardCornersSB at full size when the coarse search fails on a frame the fast check accepts"},
      draw_option()},
     run_checkerboard});

}  // namespace
}  // namespace mcl::tools
