// mcloc calibrate-extrinsics: a camera pose in map from fixed targets (PnP).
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

mcl::detect::BlobDetectorParams reference_blob_params(const std::string& hsv) {
  auto params = mcl::calib::default_reference_blob_params();  // orange
  if (!hsv.empty()) {
    std::stringstream ss(hsv);
    std::string part;
    std::vector<int> v;
    while (std::getline(ss, part, ',')) v.push_back(std::stoi(part));
    if (v.size() != 6) throw UsageError("--hsv expects hmin,hmax,smin,smax,vmin,vmax (OpenCV 8-bit HSV)");
    params.classes[0] = {0, "reference", v[0], v[1], v[2], v[3], v[4], v[5]};
  }
  return params;
}

// What one run works on: the calibration, the camera's image and the PnP options.
struct ExtrinsicsRun {
  const ParsedArgs& args;
  mcl::camera::CameraCalibration calib;
  cv::Mat bgr;
  mcl::calib::PnpOptions pnp;
};

// The map points a pose was solved from, and the pose.
struct SolvedPose {
  std::vector<Eigen::Vector3d> points_map;
  mcl::calib::PnpResult pose;
};

// A pose from an image of another size than the calibration's would be silently wrong.
cv::Mat read_image_for(const std::string& image_path, const mcl::camera::CameraCalibration& calib) {
  const cv::Mat bgr = cv::imread(image_path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error("cannot read image '" + image_path + "'");
  if (bgr.cols != calib.width || bgr.rows != calib.height) {
    throw std::runtime_error("image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                             " but the calibration is for " + std::to_string(calib.width) + "x" +
                             std::to_string(calib.height));
  }
  return bgr;
}

// Detected targets: the shared pipeline of the extrinsic_calibrator node.
SolvedPose solve_detected(const ExtrinsicsRun& run, const std::string& method, const mcl::calib::ReferencePoints& ref,
                          nlohmann::json& out) {
  mcl::calib::ExtrinsicInputs in;
  in.reference = ref;
  in.blobs = reference_blob_params(run.args.get("hsv"));
  in.tags = mcl::calib::default_tag_params();
  in.tags.family = run.args.get("tag-family", in.tags.family);
  in.max_numbering_rms_px = run.args.get_double("max-rms", 3.0);
  in.pnp = run.pnp;
  const auto sol = mcl::calib::solve_camera_from_image(method, run.bgr, run.calib, in);
  out.update({{"targets", method},
              {"blobs", sol.blobs_detected},
              {"reference_points_used", sol.reference_points_used},
              {"board_corners_used", sol.board_corners_used},
              {"tag_corners_used", sol.tag_corners_used},
              {"tag_ids", sol.tag_ids},
              {"notes", sol.notes}});
  return {sol.points_map, sol.pose};
}

// {"1": [u, v], ...}: the pixel of each numbered point, by hand.
SolvedPose solve_hand_pixels(const ExtrinsicsRun& run, const mcl::calib::ReferencePoints& ref) {
  SolvedPose solved;
  std::vector<Eigen::Vector2d> px;
  const auto j = read_json_file(run.args.get("pixels"));
  for (size_t i = 0; i < ref.ids.size(); ++i) {
    const auto key = std::to_string(ref.ids[i]);
    if (!j.contains(key)) continue;
    solved.points_map.push_back(ref.points_map[i]);
    px.emplace_back(j[key][0].get<double>(), j[key][1].get<double>());
  }
  solved.pose = mcl::calib::solve_pnp(solved.points_map, px, run.calib, run.pnp);
  return solved;
}

// --points or --distances: hand-given pixels, or the file's targets as detected.
SolvedPose solve_reference_file(const ExtrinsicsRun& run, nlohmann::json& out) {
  const auto& args = run.args;
  const auto ref =
      mcl::calib::read_reference_points_file(args.has("points") ? args.get("points") : args.get("distances"));
  if (ref.from_distances) out["distance_fit"] = {{"rms_m", ref.fit_rms_m}, {"max_m", ref.fit_max_m}};
  if (args.has("pixels")) return solve_hand_pixels(run, ref);
  const std::string targets = args.get("targets", "all");
  const auto& methods = mcl::calib::extrinsic_methods();
  if (std::find(methods.begin(), methods.end(), targets) == methods.end()) {
    throw UsageError("--targets must be points, board, tags or all");
  }
  return solve_detected(run, targets, ref, out);
}

// Board on the floor at the map origin: corner 0 at (0, 0), x along the board's first axis.
SolvedPose solve_floor_board(const ExtrinsicsRun& run) {
  const auto board = board_from(run.args);
  const auto corners = mcl::calib::find_board_corners(run.bgr, board);
  if (!corners) throw std::runtime_error("no " + run.args.get("board") + " board found in the image: check --board");
  SolvedPose solved;
  std::vector<Eigen::Vector2d> px;
  const auto obj = mcl::calib::board_object_points(board);
  for (size_t i = 0; i < obj.size(); ++i) {
    solved.points_map.emplace_back(obj[i].x, obj[i].y, obj[i].z);
    px.emplace_back((*corners)[i].x, (*corners)[i].y);
  }
  solved.pose = mcl::calib::solve_pnp(solved.points_map, px, run.calib, run.pnp);
  return solved;
}

void add_pose_json(const SolvedPose& solved, nlohmann::json& out) {
  const auto& res = solved.pose;
  const Eigen::Vector3d centre = res.camera_centre();
  const Eigen::Quaterniond q(res.T_map_camera().linear());
  out.update(
      {{"rms_px", res.rms_px},
       {"points", solved.points_map.size()},
       {"method", res.method},
       {"residuals_px", res.residuals_px},
       {"camera_center_m", {centre.x(), centre.y(), centre.z()}},
       {"T_map_cam",
        {{"translation", {centre.x(), centre.y(), centre.z()}}, {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}}},
       {"centre_sd_m",
        {std::sqrt(res.centre_covariance(0, 0)), std::sqrt(res.centre_covariance(1, 1)),
         std::sqrt(res.centre_covariance(2, 2))}},
       {"pose_covariance", matrix_json(res.covariance)}});
}

int run_extrinsics(const ParsedArgs& args) {
  ExtrinsicsRun run{args, mcl::camera::read_camera_info_file(args.require("camera")), {}, {}};
  const int sources = args.has("points") + args.has("distances") + args.has("board") + args.has("tags");
  if (sources != 1) throw UsageError("give exactly one of --points, --distances, --board, --tags");
  run.bgr = read_image_for(args.require("image"), run.calib);
  run.pnp.method = mcl::calib::pnp_method_from_name(args.get("method", "auto"));
  run.pnp.ransac = args.flag("ransac");
  nlohmann::json out;
  SolvedPose solved;
  if (args.has("points") || args.has("distances")) {
    solved = solve_reference_file(run, out);
  } else if (args.has("board")) {
    solved = solve_floor_board(run);
  } else {
    mcl::calib::ReferencePoints ref;
    ref.tags = mcl::calib::read_tag_poses_file(args.get("tags"));
    solved = solve_detected(run, "tags", ref, out);
  }
  add_pose_json(solved, out);
  emit(args, out);
  return 0;
}

MCLOC_COMMAND({"calibrate-extrinsics",
               "camera pose in map from reference points, a distance matrix, a floor board or AprilTags (PnP)",
               "--camera cam.yaml (--points points.yaml | --distances dist.yaml | --board WxH --square S | "
               "--tags tags.yaml) --image IMG [--targets all|points|board|tags] [--pixels px.json] [--json]",
               {{"camera", "cam.yaml", "camera_info YAML"},
                {"image", "IMG", "the camera's image"},
                {"points", "points.yaml", "reference point coordinates (reference_points.yaml format)"},
                {"distances", "dist.yaml", "measured distance matrix (reference_points.yaml format)"},
                {"board", "COLSxROWS", "floor checkerboard defining map (corner 0 = origin)"},
                {"square", "M", "board square size in metres"},
                {"tags", "tags.yaml", "AprilTags with known poses"},
                {"targets", "NAME",
                 "with --points/--distances: which targets of the file to use: all (default:"
                 " points + its board + its tags, weighted), points, board, tags"},
                {"tag-family", "NAME", "AprilTag family (default tag36h11)"},
                {"pixels", "px.json", "pixel of each point by id ({\"1\": [u, v]}) instead of blob detection"},
                {"hsv", "h,h,s,s,v,v", "colour range of the reference points (default orange)"},
                {"max-rms", "PX", "largest acceptable RMS when numbering blobs (default 3)"},
                {"method", "NAME", "auto, sqpnp, epnp, ippe, iterative"},
                {"ransac", "", "RANSAC before the refinement"}},
               run_extrinsics});

}  // namespace
}  // namespace mcl::tools
