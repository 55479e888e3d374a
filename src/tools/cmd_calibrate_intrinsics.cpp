// mcloc calibrate-intrinsics: intrinsic calibration from chessboard images.
#include "calibrate_args.hpp"

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/calib/intrinsic.hpp"
#include "multicam_localization/calib/stereo.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/io/atomic_file.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <sstream>

namespace mcl::tools {
namespace {

using Clock = std::chrono::steady_clock;

// The views where the board was found, each with the index of its image, and the images without.
struct FoundViews {
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> image_of_view;
  nlohmann::json images_without_board = nlohmann::json::array();
};

FoundViews found_views(const LoadedViews& views, const std::vector<std::string>& paths) {
  FoundViews found;
  for (size_t i = 0; i < views.corners.size(); ++i) {
    if (views.corners[i].empty()) {
      found.images_without_board.push_back(paths[i]);
    } else {
      found.corners.push_back(views.corners[i]);
      found.image_of_view.push_back(static_cast<int>(i));
    }
  }
  return found;
}

nlohmann::json per_view_json(const mcl::calib::IntrinsicResult& res, const FoundViews& found,
                             const std::vector<std::string>& paths) {
  nlohmann::json per_view = nlohmann::json::array();
  for (size_t k = 0; k < found.corners.size(); ++k) {
    const auto used = std::find(res.used_views.begin(), res.used_views.end(), static_cast<int>(k));
    nlohmann::json e = {{"image", paths[found.image_of_view[k]]},
                        {"used", used != res.used_views.end()},
                        {"initial_rms_px", res.initial_per_view_rms_px[k]}};
    if (used != res.used_views.end()) e["rms_px"] = res.per_view_rms_px[used - res.used_views.begin()];
    per_view.push_back(e);
  }
  return per_view;
}

nlohmann::json intrinsics_json(const mcl::calib::IntrinsicResult& res, const FoundViews& found,
                               const std::vector<std::string>& paths, double detect_s, double total_s) {
  const auto& c = res.calibration;
  nlohmann::json out = {
      {"rms_px", res.rms_px},
      {"image_width", c.width},
      {"image_height", c.height},
      {"camera_matrix", matrix_json(c.K)},
      {"distortion_model", c.distortion_model},
      {"distortion", c.D},
      {"flags", res.flags},
      {"views_found", found.corners.size()},
      {"views_used", res.used_views.size()},
      {"views_rejected", res.rejected_views.size()},
      {"images_without_board", found.images_without_board},
      {"per_view", per_view_json(res, found, paths)},
      {"coverage",
       {{"x", res.coverage.x}, {"y", res.coverage.y}, {"size", res.coverage.size}, {"skew", res.coverage.skew}}},
      {"warnings", res.warnings},
      {"detect_s", detect_s},
      {"total_s", total_s}};
  if (res.focal_check.checked) {
    out["focal_check"] = {{"ok", res.focal_check.ok},
                          {"expected_fx_px", res.focal_check.expected_fx_px},
                          {"message", res.focal_check.message}};
  }
  return out;
}

int run_intrinsics(const ParsedArgs& args) {
  const auto board = board_from(args);
  const auto options = intrinsic_options(args);
  std::vector<std::string> paths = args.positional();
  for (const auto& p : args.get_all("images")) paths.push_back(p);
  if (paths.empty()) throw UsageError("give the board images (IMAGES... or --images)");
  const auto t0 = Clock::now();
  const auto views = load_views(paths, board, refinement_from(args));
  const FoundViews found = found_views(views, paths);
  const auto res =
      mcl::calib::calibrate_intrinsics(found.corners, views.size, board, options, args.get("camera-name", "camera"));
  const double total_s = std::chrono::duration<double>(Clock::now() - t0).count();
  nlohmann::json out = intrinsics_json(res, found, paths, views.detect_s, total_s);
  if (args.has("out")) {
    write_calibration(args.get("out"), res.calibration);
    out["written"] = args.get("out");
  }
  emit(args, out);
  return 0;
}

MCLOC_COMMAND({"calibrate-intrinsics",
               "intrinsic calibration from chessboard images (cv::calibrateCamera), camera_info YAML out",
               "--board 9x6 --square 0.025 [--fix-aspect-ratio] [--rational] [--fisheye] [--out cam.yaml] [--json] "
               "IMAGES...",
               with_flags({{"board", "COLSxROWS", "inner corners, e.g. 9x6"},
                           {"square", "M", "square size in metres (default 0.025)"},
                           {"out", "cam.yaml", "write the calibration (camera_info YAML, atomic, .bak kept)"},
                           {"camera-name", "NAME", "camera_name in the file"},
                           {"images", "IMG", "board images (alternative to positional)", true}}),
               run_intrinsics});

}  // namespace
}  // namespace mcl::tools
