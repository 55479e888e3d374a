// mcloc calibrate-intrinsics / calibrate-stereo / calibrate-extrinsics: the calib module from files.
#include "command.hpp"

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/calib/intrinsic.hpp"
#include "multicam_localization/calib/stereo.hpp"
#include "multicam_localization/camera/atomic_file.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/blob_detector.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <sstream>

namespace {

using mcl::tools::ParsedArgs;
using mcl::tools::UsageError;
using Clock = std::chrono::steady_clock;

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

mcl::calib::BoardSpec board_from(const ParsedArgs& args) {
  try {
    return mcl::calib::BoardSpec::parse(args.require("board"), args.get_double("square", 0.025));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

mcl::calib::IntrinsicOptions intrinsic_options(const ParsedArgs& args) {
  mcl::calib::IntrinsicOptions o;
  o.fix_aspect_ratio = args.flag("fix-aspect-ratio");
  o.zero_tangential = args.flag("zero-tangent");
  o.rational_model = args.flag("rational");
  o.fix_k3 = args.flag("fix-k3");
  o.fix_principal_point = args.flag("fix-principal-point");
  o.fisheye = args.flag("fisheye");
  o.outlier_factor = args.get_double("outlier-factor", 3.0);
  o.focal_length_mm = args.get_double("focal-mm", 0.0);
  o.sensor_width_mm = args.get_double("sensor-width-mm", 0.0);
  if (o.rational_model && o.fisheye) throw UsageError("--rational and --fisheye are different models: pick one");
  return o;
}

mcl::calib::CornerRefinement refinement_from(const ParsedArgs& args) {
  return {static_cast<int>(args.get_int("subpix-window", 0)), args.get_double("subpix-eps", 0.001)};
}

struct LoadedViews {
  std::vector<std::vector<cv::Point2f>> corners;  // empty entry = no board found
  cv::Size size;
  double detect_s = 0;
};

LoadedViews load_views(const std::vector<std::string>& paths, const mcl::calib::BoardSpec& board,
                       const mcl::calib::CornerRefinement& refinement) {
  LoadedViews v;
  const auto t0 = Clock::now();
  for (const auto& path : paths) {
    const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw std::runtime_error("cannot read image '" + path + "'");
    if (v.size.area() == 0) v.size = img.size();
    if (img.size() != v.size) {
      throw std::runtime_error("image '" + path + "' is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                               ", the first was " + std::to_string(v.size.width) + "x" + std::to_string(v.size.height) +
                               ": calibrate one resolution at a time");
    }
    auto c = mcl::calib::find_board_corners(img, board, true, refinement);
    v.corners.push_back(c ? *c : std::vector<cv::Point2f>{});
  }
  v.detect_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return v;
}

void write_calibration(const std::string& path, const mcl::camera::CameraCalibration& c) {
  if (c.distortion_model == "equidistant") {
    // The camera module's validator knows pinhole models only; the YAML layout is the same.
    mcl::camera::write_file_atomically(path, mcl::camera::camera_info_to_yaml(c));
  } else {
    mcl::camera::write_camera_info_file(path, c);
  }
}

int run_intrinsics(const ParsedArgs& args) {
  const auto board = board_from(args);
  const auto options = intrinsic_options(args);
  std::vector<std::string> paths = args.positional();
  for (const auto& p : args.get_all("images")) paths.push_back(p);
  if (paths.empty()) throw UsageError("give the board images (IMAGES... or --images)");
  const auto t0 = Clock::now();
  const auto views = load_views(paths, board, refinement_from(args));
  std::vector<std::vector<cv::Point2f>> found;
  std::vector<int> image_of_view;
  nlohmann::json no_board = nlohmann::json::array();
  for (size_t i = 0; i < views.corners.size(); ++i) {
    if (views.corners[i].empty()) {
      no_board.push_back(paths[i]);
    } else {
      found.push_back(views.corners[i]);
      image_of_view.push_back(static_cast<int>(i));
    }
  }
  const auto res = mcl::calib::calibrate_intrinsics(found, views.size, board, options, args.get("camera-name", "camera"));
  const double total_s = std::chrono::duration<double>(Clock::now() - t0).count();
  nlohmann::json per_view = nlohmann::json::array();
  for (size_t k = 0; k < found.size(); ++k) {
    const auto used = std::find(res.used_views.begin(), res.used_views.end(), static_cast<int>(k));
    nlohmann::json e = {{"image", paths[image_of_view[k]]}, {"used", used != res.used_views.end()},
                        {"initial_rms_px", res.initial_per_view_rms_px[k]}};
    if (used != res.used_views.end()) e["rms_px"] = res.per_view_rms_px[used - res.used_views.begin()];
    per_view.push_back(e);
  }
  const auto& c = res.calibration;
  nlohmann::json out = {{"rms_px", res.rms_px},
                        {"image_width", c.width},
                        {"image_height", c.height},
                        {"camera_matrix", matrix_json(c.K)},
                        {"distortion_model", c.distortion_model},
                        {"distortion", c.D},
                        {"flags", res.flags},
                        {"views_found", found.size()},
                        {"views_used", res.used_views.size()},
                        {"views_rejected", res.rejected_views.size()},
                        {"images_without_board", no_board},
                        {"per_view", per_view},
                        {"coverage", {{"x", res.coverage.x}, {"y", res.coverage.y}, {"size", res.coverage.size},
                                      {"skew", res.coverage.skew}}},
                        {"warnings", res.warnings},
                        {"detect_s", views.detect_s},
                        {"total_s", total_s}};
  if (res.focal_check.checked) {
    out["focal_check"] = {{"ok", res.focal_check.ok}, {"expected_fx_px", res.focal_check.expected_fx_px},
                          {"message", res.focal_check.message}};
  }
  if (args.has("out")) {
    write_calibration(args.get("out"), c);
    out["written"] = args.get("out");
  }
  mcl::tools::emit(args, out);
  return 0;
}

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
                        {"left", {{"camera_matrix", matrix_json(res.left.K)}, {"distortion", res.left.D},
                                  {"projection_matrix", matrix_json(res.left.P)}}},
                        {"right", {{"camera_matrix", matrix_json(res.right.K)}, {"distortion", res.right.D},
                                   {"projection_matrix", matrix_json(res.right.P)}}},
                        {"total_s", std::chrono::duration<double>(Clock::now() - t0).count()}};
  if (args.has("out-left")) mcl::camera::write_camera_info_file(args.get("out-left"), res.left);
  if (args.has("out-right")) mcl::camera::write_camera_info_file(args.get("out-right"), res.right);
  mcl::tools::emit(args, out);
  return 0;
}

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

int run_extrinsics(const ParsedArgs& args) {
  const auto calib = mcl::camera::read_camera_info_file(args.require("camera"));
  const int sources = args.has("points") + args.has("distances") + args.has("board") + args.has("tags");
  if (sources != 1) throw UsageError("give exactly one of --points, --distances, --board, --tags");
  const std::string image_path = args.require("image");
  const cv::Mat bgr = cv::imread(image_path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error("cannot read image '" + image_path + "'");
  if (bgr.cols != calib.width || bgr.rows != calib.height) {
    throw std::runtime_error("image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                             " but the calibration is for " + std::to_string(calib.width) + "x" +
                             std::to_string(calib.height));
  }
  mcl::calib::PnpOptions pnp;
  pnp.method = mcl::calib::pnp_method_from_name(args.get("method", "auto"));
  pnp.ransac = args.flag("ransac");
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> px;
  nlohmann::json out;
  mcl::calib::PnpResult res;
  // Detected targets: the shared pipeline of the extrinsic_calibrator node.
  const auto solve_detected = [&](const std::string& method, const mcl::calib::ReferencePoints& ref) {
    mcl::calib::ExtrinsicInputs in;
    in.reference = ref;
    in.blobs = reference_blob_params(args.get("hsv"));
    in.tags = mcl::calib::default_tag_params();
    in.tags.family = args.get("tag-family", in.tags.family);
    in.max_numbering_rms_px = args.get_double("max-rms", 3.0);
    in.pnp = pnp;
    const auto sol = mcl::calib::solve_camera_from_image(method, bgr, calib, in);
    pts = sol.points_map;
    res = sol.pose;
    out.update({{"targets", method},
                {"blobs", sol.blobs_detected},
                {"reference_points_used", sol.reference_points_used},
                {"board_corners_used", sol.board_corners_used},
                {"tag_corners_used", sol.tag_corners_used},
                {"tag_ids", sol.tag_ids},
                {"notes", sol.notes}});
  };
  if (args.has("points") || args.has("distances")) {
    const auto ref = mcl::calib::read_reference_points_file(args.has("points") ? args.get("points") : args.get("distances"));
    if (ref.from_distances) out["distance_fit"] = {{"rms_m", ref.fit_rms_m}, {"max_m", ref.fit_max_m}};
    if (args.has("pixels")) {
      // {"1": [u, v], ...}: the pixel of each numbered point, by hand.
      const auto j = mcl::tools::read_json_file(args.get("pixels"));
      for (size_t i = 0; i < ref.ids.size(); ++i) {
        const auto key = std::to_string(ref.ids[i]);
        if (!j.contains(key)) continue;
        pts.push_back(ref.points_map[i]);
        px.emplace_back(j[key][0].get<double>(), j[key][1].get<double>());
      }
      res = mcl::calib::solve_pnp(pts, px, calib, pnp);
    } else {
      const std::string targets = args.get("targets", "all");
      const auto& methods = mcl::calib::extrinsic_methods();
      if (std::find(methods.begin(), methods.end(), targets) == methods.end()) {
        throw UsageError("--targets must be points, board, tags or all");
      }
      solve_detected(targets, ref);
    }
  } else if (args.has("board")) {
    // Board on the floor at the map origin: corner 0 at (0, 0), x along the board's first axis.
    const auto board = board_from(args);
    const auto corners = mcl::calib::find_board_corners(bgr, board);
    if (!corners) throw std::runtime_error("no " + args.get("board") + " board found in the image: check --board");
    const auto obj = mcl::calib::board_object_points(board);
    for (size_t i = 0; i < obj.size(); ++i) {
      pts.emplace_back(obj[i].x, obj[i].y, obj[i].z);
      px.emplace_back((*corners)[i].x, (*corners)[i].y);
    }
    res = mcl::calib::solve_pnp(pts, px, calib, pnp);
  } else {
    mcl::calib::ReferencePoints ref;
    ref.tags = mcl::calib::read_tag_poses_file(args.get("tags"));
    solve_detected("tags", ref);
  }
  const Eigen::Vector3d centre = res.camera_centre();
  const Eigen::Quaterniond q(res.T_map_cam().linear());
  out.update({{"rms_px", res.rms_px},
              {"points", pts.size()},
              {"method", res.method},
              {"residuals_px", res.residuals_px},
              {"camera_center_m", {centre.x(), centre.y(), centre.z()}},
              {"T_map_cam", {{"translation", {centre.x(), centre.y(), centre.z()}},
                             {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}}},
              {"centre_sd_m", {std::sqrt(res.centre_covariance(0, 0)), std::sqrt(res.centre_covariance(1, 1)),
                               std::sqrt(res.centre_covariance(2, 2))}},
              {"pose_covariance", matrix_json(res.covariance)}});
  mcl::tools::emit(args, out);
  return 0;
}

const std::vector<mcl::tools::OptionSpec> kIntrinsicFlags{
    {"fix-aspect-ratio", "", "CALIB_FIX_ASPECT_RATIO (fx = fy)"},
    {"zero-tangent", "", "CALIB_ZERO_TANGENT_DIST"},
    {"rational", "", "rational_polynomial model (k1..k6)"},
    {"fix-k3", "", "CALIB_FIX_K3"},
    {"fix-principal-point", "", "CALIB_FIX_PRINCIPAL_POINT"},
    {"fisheye", "", "cv::fisheye model (equidistant)"},
    {"outlier-factor", "F", "reject views above F x median view RMS (0 = keep all; default 3)"},
    {"focal-mm", "MM", "lens focal length for the seed-001 eq. 6 check"},
    {"sensor-width-mm", "MM", "sensor width for the eq. 6 check"},
    {"subpix-window", "PX", "cornerSubPix half window (default: from the corner spacing)"},
    {"subpix-eps", "PX", "cornerSubPix stop criterion (default 0.001)"}};

std::vector<mcl::tools::OptionSpec> with_flags(std::vector<mcl::tools::OptionSpec> specs) {
  specs.insert(specs.end(), kIntrinsicFlags.begin(), kIntrinsicFlags.end());
  return specs;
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
                {"targets", "NAME", "with --points/--distances: which targets of the file to use: all (default:"
                                    " points + its board + its tags, weighted), points, board, tags"},
                {"tag-family", "NAME", "AprilTag family (default tag36h11)"},
                {"pixels", "px.json", "pixel of each point by id ({\"1\": [u, v]}) instead of blob detection"},
                {"hsv", "h,h,s,s,v,v", "colour range of the reference points (default orange)"},
                {"max-rms", "PX", "largest acceptable RMS when numbering blobs (default 3)"},
                {"method", "NAME", "auto, sqpnp, epnp, ippe, iterative"},
                {"ransac", "", "RANSAC before the refinement"}},
               run_extrinsics});

}  // namespace
