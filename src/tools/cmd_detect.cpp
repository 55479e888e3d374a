// mcloc detect-blobs | detect-checkerboard | detect-tags: run a detector on image files.
// Output: one JSON object per image and line with --json (the ObservationSet JSON of
// observation.hpp plus "image" and "time_ms"); an image that cannot be read gives
// {"image", "ok": false, "error"} and exit code 1 after the others are processed.
#include "command.hpp"

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/checkerboard_detector.hpp"
#include "multicam_localization/detect/draw.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <iostream>

namespace {

using mcl::detect::ObservationSet;
using mcl::tools::ParsedArgs;
using mcl::tools::UsageError;

// Runs `detect` on every positional image; prints one object per image.
int for_each_image(const ParsedArgs& args, int imread_flags, const std::function<ObservationSet(const cv::Mat&)>& detect,
                   const std::function<void(const ObservationSet&, nlohmann::json&)>& extra = {}) {
  if (args.positional().empty()) throw UsageError("give at least one IMAGE");
  int status = 0;
  for (const auto& path : args.positional()) {
    nlohmann::json out;
    const cv::Mat image = cv::imread(path, imread_flags);
    if (image.empty()) {
      out = {{"image", path}, {"ok", false}, {"error", "cannot read image '" + path + "' (missing or not an image)"}};
      status = 1;
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const ObservationSet set = detect(image);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      out = set;
      out["image"] = path;
      out["ok"] = true;
      out["time_ms"] = ms;
      if (extra) extra(set, out);
      if (args.has("draw")) {
        cv::Mat canvas = image.channels() == 3 ? image.clone() : cv::Mat();
        if (canvas.empty()) cv::cvtColor(image, canvas, cv::COLOR_GRAY2BGR);
        mcl::detect::draw_observations(canvas, set);
        const auto file = std::filesystem::path(args.get("draw")) /
                          (std::filesystem::path(path).stem().string() + "_detections.png");
        if (!cv::imwrite(file.string(), canvas)) throw std::runtime_error("cannot write " + file.string());
        out["drawn"] = file.string();
      }
    }
    if (args.json())
      std::cout << out.dump() << std::endl;
    else
      mcl::tools::emit(args, out);
  }
  return status;
}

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
  for (const auto& r : args.get_all("roi")) p.rois.push_back(parse_roi(r));
  const mcl::detect::BlobDetector detector(p);
  return for_each_image(args, cv::IMREAD_COLOR, [&](const cv::Mat& img) { return detector.detect(img); });
}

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

int run_tags(const ParsedArgs& args) {
  mcl::detect::AprilTagParams p;
  p.family = args.get("family", p.family);
  p.decimate = args.get_double("decimate", p.decimate);
  p.threads = static_cast<int>(args.get_int("threads", p.threads));
  p.min_decision_margin = args.get_double("min-margin", p.min_decision_margin);
  p.small_tag_pass = !args.flag("no-small-tag-pass");
  p.small_tag_min_px = args.get_double("small-tag-min", p.small_tag_min_px);
  p.small_tag_max_px = args.get_double("small-tag-max", p.small_tag_max_px);
  const mcl::detect::AprilTagDetector detector(p);
  const double tag_size_m = args.get_double("tag-size", 0.0);
  std::optional<mcl::camera::PinholeCamera> camera;
  if (args.has("camera")) camera = mcl::camera::read_camera_info_file(args.get("camera")).pinhole();
  if (tag_size_m > 0 && !camera) throw UsageError("--tag-size needs --camera cam.yaml for the poses");
  auto poses = [&](const ObservationSet& set, nlohmann::json& out) {
    if (!camera || tag_size_m <= 0) return;
    nlohmann::json list = nlohmann::json::array();
    for (const auto& pose : mcl::detect::estimate_tag_poses(set, *camera, tag_size_m)) {
      const Eigen::Vector3d t = pose.T_camera_tag.translation();
      const Eigen::Vector3d r = mcl::geometry::rodrigues_from_rotation(pose.T_camera_tag.linear());
      list.push_back({{"id", pose.id},
                      {"t_camera_tag_m", {t.x(), t.y(), t.z()}},
                      {"rvec_camera_tag", {r.x(), r.y(), r.z()}},
                      {"reprojection_rms_px", pose.reprojection_rms_px}});
    }
    out["poses"] = list;
  };
  return for_each_image(args, cv::IMREAD_GRAYSCALE, [&](const cv::Mat& img) { return detector.detect(img); }, poses);
}

const mcl::tools::OptionSpec kDraw{"draw", "DIR", "also write <image>_detections.png with the detections drawn into DIR"};

MCLOC_COMMAND({"detect-blobs",
               "detect colour blobs (HSV classes, z-sigma refinement, circularity) in images",
               "--classes classes.yaml [--z 2] [--t 0.75] [--min-area px2] [--half] [--roi x,y,w,h...] [--json] IMAGE...",
               {{"classes", "classes.yaml", "colour classes (config/blob_classes.yaml format)"},
                {"z", "Z", "refinement threshold in standard deviations (0 = off; default 2)"},
                {"t", "T", "circularity threshold (IoU with the equal-area disc; default 0.75)"},
                {"min-area", "PX2", "minimum blob area, full-resolution px^2 (default 20)"},
                {"max-area", "PX2", "maximum blob area (default 0 = none)"},
                {"merge-distance", "PX", "merge same-class centroids closer than this (default 4)"},
                {"edge-sigma", "PX", "boundary noise of the covariance model (default 3.4 = JPEG q10)"},
                {"half", "", "detect at half resolution (results in full-resolution pixels)"},
                {"roi", "x,y,w,h", "region of interest (repeatable)", true},
                kDraw},
               run_blobs});

MCLOC_COMMAND({"detect-checkerboard",
               "detect a chessboard's inner corners (canonical order) in images",
               "[--cols 9] [--rows 6] [--max-width 640] [--no-fast-check] [--sb] [--json] IMAGE...",
               {{"cols", "N", "inner corners per row (default 9)"},
                {"rows", "N", "inner corners per column (default 6)"},
                {"max-width", "PX", "coarse search on a copy at most this wide (default 640, 0 = full size)"},
                {"no-fast-check", "", "disable CALIB_CB_FAST_CHECK"},
                {"sb", "", "use cv::findChessboardCornersSB"},
                {"no-sb-fallback", "", "no findChessboardCornersSB at full size when the coarse search fails on a frame the fast check accepts"},
                kDraw},
               run_checkerboard});

MCLOC_COMMAND({"detect-tags",
               "detect AprilTags (libapriltag) in images, optionally with their poses",
               "[--family tag36h11] [--decimate 2] [--no-small-tag-pass] [--tag-size m --camera cam.yaml] [--json] IMAGE...",
               {{"family", "NAME", "tag family (default tag36h11)"},
                {"decimate", "D", "quad_decimate (default 2)"},
                {"threads", "N", "detector threads (default 1)"},
                {"min-margin", "M", "drop detections with a lower decision margin (default 0)"},
                {"no-small-tag-pass", "", "no full-resolution second pass around small dark squares (decimate > 1)"},
                {"small-tag-min", "PX", "smallest tag side the second pass looks for (default 8)"},
                {"small-tag-max", "PX", "largest tag side the second pass looks for (default 24 x decimate)"},
                {"tag-size", "M", "tag side in metres: adds each tag's pose (needs --camera)"},
                {"camera", "cam.yaml", "camera_info YAML for the poses"},
                kDraw},
               run_tags});

}  // namespace
