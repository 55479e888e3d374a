// mcloc detect-tags: AprilTags in image files, optionally with their poses (detect_images.hpp for the output).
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
  auto poses = [&](const detect::ObservationSet& set, nlohmann::json& out) {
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
  return for_each_image(
      args, cv::IMREAD_GRAYSCALE, [&](const cv::Mat& img) { return detector.detect(img); }, poses);
}

MCLOC_COMMAND(
    {"detect-tags",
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
      draw_option()},
     run_tags});

}  // namespace
}  // namespace mcl::tools
