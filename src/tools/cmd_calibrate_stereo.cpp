// mcloc calibrate-stereo: stereo calibration and rectification from chessboard pairs.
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

int run_stereo(const ParsedArgs& args) {
  const auto board = board_from(args);
  mcl::calib::StereoOptions options;
  options.intrinsics = intrinsic_options(args);
  options.alpha = args.get_double("alpha", 0.0);
  const auto left_paths = args.get_all("left"), right_paths = args.get_all("right");
  if (left_paths.empty() || left_paths.size() != right_paths.size()) {
    throw UsageError("give as many --left as --right images (same board pose, same order)");
  }
  const auto refinement = refinement_from(args);
  const auto t0 = Clock::now();
  const auto left = load_views(left_paths, board, refinement), right = load_views(right_paths, board, refinement);
  if (left.size != right.size) throw std::runtime_error("left and right images differ in size");
  const auto res = mcl::calib::calibrate_stereo(left.corners, right.corners, left.size, board, options,
                                                args.get("left-name", "left"), args.get("right-name", "right"));
  nlohmann::json out = {{"rms_px", res.rms_px},
                        {"pairs_used", res.pairs_used},
                        {"left_rms_px", res.left_rms_px},
                        {"right_rms_px", res.right_rms_px},
                        {"per_view_rms_px", res.per_view_rms_px},
                        {"baseline_m", res.baseline_m},
                        {"R", matrix_json(res.R)},
                        {"T", {res.T.x(), res.T.y(), res.T.z()}},
                        {"left",
                         {{"camera_matrix", matrix_json(res.left.K)},
                          {"distortion", res.left.D},
                          {"projection_matrix", matrix_json(res.left.P)}}},
                        {"right",
                         {{"camera_matrix", matrix_json(res.right.K)},
                          {"distortion", res.right.D},
                          {"projection_matrix", matrix_json(res.right.P)}}},
                        {"total_s", std::chrono::duration<double>(Clock::now() - t0).count()}};
  if (args.has("out-left")) mcl::camera::write_camera_info_file(args.get("out-left"), res.left);
  if (args.has("out-right")) mcl::camera::write_camera_info_file(args.get("out-right"), res.right);
  emit(args, out);
  return 0;
}

MCLOC_COMMAND({"calibrate-stereo",
               "stereo calibration + rectification; left/right camera_info files for stereo_image_proc",
               "--board WxH --square S --left L... --right R... [--out-left l.yaml] [--out-right r.yaml] [--json]",
               with_flags({{"board", "COLSxROWS", "inner corners"},
                           {"square", "M", "square size in metres"},
                           {"left", "IMG", "left images", true},
                           {"right", "IMG", "right images (same poses, same order)", true},
                           {"alpha", "A", "stereoRectify free scaling 0..1 (default 0)"},
                           {"out-left", "l.yaml", "left camera_info"},
                           {"out-right", "r.yaml", "right camera_info"},
                           {"left-name", "NAME", "camera_name of the left camera"},
                           {"right-name", "NAME", "camera_name of the right camera"}}),
               run_stereo});

}  // namespace
}  // namespace mcl::tools
