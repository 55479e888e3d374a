// mcloc calibrate-rig: every camera of a rig from a waved board (calib/rig_solver.hpp), from video
// files or image folders, optionally anchored to map by the reference points / floor targets seen
// in one still image.
#include "command.hpp"

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/calib/rig_solver.hpp"
#include "multicam_localization/calib/rig_sources.hpp"
#include "multicam_localization/calib/rig_target.hpp"
#include "multicam_localization/camera/camera_info.hpp"

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

namespace {

using mcl::tools::ParsedArgs;
using mcl::tools::UsageError;
namespace calib = mcl::calib;
using mcl::geometry::Transform;

std::pair<std::string, std::string> name_value(const std::string& text, const std::string& option) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw UsageError("--" + option + " '" + text + "': expected NAME=PATH");
  return {text.substr(0, eq), text.substr(eq + 1)};
}

nlohmann::json camera_info_json(const mcl::camera::CameraCalibration& c) {
  nlohmann::json K = nlohmann::json::array(), R = nlohmann::json::array(), P = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) K.push_back(c.K(r, k)), R.push_back(c.R(r, k));
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) P.push_back(c.P(r, k));
  return {{"camera_name", c.camera_name},
          {"width", c.width},
          {"height", c.height},
          {"distortion_model", c.distortion_model},
          {"K", K},
          {"D", c.D},
          {"R", R},
          {"P", P}};
}

nlohmann::json transform_json(const Transform& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  return {{"translation", {t.x(), t.y(), t.z()}}, {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

struct CameraFrames {
  std::string name, path;
  cv::Size size;
  std::vector<calib::FrameKey> keys;     // frames with a view
  std::vector<calib::TargetView> views;  // same order
  int frames = 0, skipped = 0, wrong_size = 0;
  std::string error;
};

// Reads one camera's source and detects the board in every frame; progress lines on stderr.
void detect_camera(CameraFrames& cam, const calib::TargetDetector& detector, std::mutex& log_mutex) {
  try {
    auto source = calib::open_frame_source(cam.path);
    calib::SourceFrame f;
    auto last = std::chrono::steady_clock::now();
    while (source->next(f)) {
      ++cam.frames;
      if (cam.size.empty()) cam.size = f.image.size();
      if (f.image.size() != cam.size) {
        ++cam.wrong_size;
        continue;
      }
      auto view = detector.detect(f.image);
      if (!view.empty()) {
        cam.keys.push_back({f.index, f.stamp_s});
        cam.views.push_back(std::move(view));
      }
      const auto now = std::chrono::steady_clock::now();
      if (now - last > std::chrono::seconds(2)) {
        last = now;
        std::lock_guard<std::mutex> lock(log_mutex);
        std::cerr << "calibrate-rig: " << cam.name << ": " << cam.frames << " frames, " << cam.views.size()
                  << " board views\n";
      }
    }
    cam.skipped = source->skipped();
  } catch (const std::exception& e) {
    cam.error = e.what();
  }
  std::lock_guard<std::mutex> lock(log_mutex);
  std::cerr << "calibrate-rig: " << cam.name << ": done, " << cam.frames << " frames, " << cam.views.size()
            << " board views" << (cam.skipped ? ", " + std::to_string(cam.skipped) + " undecodable" : "")
            << (cam.wrong_size ? ", " + std::to_string(cam.wrong_size) + " of another size (ignored)" : "") << "\n";
}

// The --source cameras (at least two, each once) and the --intrinsics given for some of them.
std::vector<CameraFrames> source_cameras(const ParsedArgs& args,
                                         std::map<std::string, mcl::camera::CameraCalibration>& given) {
  std::vector<CameraFrames> cams;
  for (const auto& s : args.get_all("source")) {
    const auto [name, path] = name_value(s, "source");
    for (const auto& c : cams)
      if (c.name == name) throw UsageError("--source: camera '" + name + "' given twice");
    CameraFrames c;
    c.name = name;
    c.path = path;
    cams.push_back(c);
  }
  if (cams.size() < 2) throw UsageError("--source: give at least two cameras (NAME=video-or-folder each)");
  for (const auto& s : args.get_all("intrinsics")) {
    const auto [name, path] = name_value(s, "intrinsics");
    if (std::none_of(cams.begin(), cams.end(), [&](const CameraFrames& c) { return c.name == name; }))
      throw UsageError("--intrinsics: no --source named '" + name + "'");
    given[name] = mcl::camera::read_camera_info_file(path);
  }
  return cams;
}

// Detection, one thread per camera (as many at once as there are cores); returns the seconds taken.
double detect_cameras(std::vector<CameraFrames>& cams, const calib::TargetDetector& detector) {
  std::mutex log_mutex;
  const unsigned workers =
      std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(), static_cast<unsigned>(cams.size())));
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  const auto t0 = std::chrono::steady_clock::now();
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (size_t i = next++; i < cams.size(); i = next++) detect_camera(cams[i], detector, log_mutex);
    });
  for (auto& t : pool) t.join();
  const double detect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& c : cams)
    if (!c.error.empty()) throw std::runtime_error("camera '" + c.name + "': " + c.error);
  return detect_s;
}

// The solver's inputs: each camera with its given intrinsics (checked against its frames' size), and
// every board view matched to an instant (sync).
void rig_inputs(const std::vector<CameraFrames>& cams,
                const std::map<std::string, mcl::camera::CameraCalibration>& given, const calib::SyncSpec& sync,
                std::vector<calib::RigCameraInput>& inputs, std::vector<calib::RigView>& views) {
  calib::FrameTimes times;
  if (sync.mode == calib::SyncSpec::Mode::kTimes)
    times = calib::parse_frame_times_csv(mcl::tools::read_text_file(sync.times_file), sync.times_file);
  std::vector<std::string> names;
  std::vector<std::vector<calib::FrameKey>> keys;
  for (const auto& c : cams) names.push_back(c.name), keys.push_back(c.keys);
  const auto instants = calib::match_frames(names, keys, sync, times);
  for (size_t c = 0; c < cams.size(); ++c) {
    calib::RigCameraInput in{cams[c].name, cams[c].size, std::nullopt};
    if (const auto g_it = given.find(cams[c].name); g_it != given.end()) {
      const auto& g = g_it->second;
      if (!cams[c].size.empty() && (g.width != cams[c].size.width || g.height != cams[c].size.height))
        throw std::runtime_error("--intrinsics " + cams[c].name + ": the camera_info is " + std::to_string(g.width) +
                                 "x" + std::to_string(g.height) + ", its source's frames are " +
                                 std::to_string(cams[c].size.width) + "x" + std::to_string(cams[c].size.height));
      in.intrinsics = g;
    }
    inputs.push_back(in);
    for (size_t k = 0; k < cams[c].views.size(); ++k)
      if (instants[c][k] >= 0) views.push_back({static_cast<int>(c), instants[c][k], cams[c].views[k]});
  }
}

// --anchor: T_map_ref from one solved camera's still image of the map's targets; nullopt without it.
struct RigAnchor {
  Transform T_map_ref;
  nlohmann::json json;
};
std::optional<RigAnchor> anchor_rig(const ParsedArgs& args, const std::vector<CameraFrames>& cams,
                                    const calib::RigSolution& sol) {
  if (!args.has("anchor")) return std::nullopt;
  const auto [name, image_path] = name_value(args.get("anchor-image"), "anchor-image");
  int k = -1;
  for (size_t c = 0; c < cams.size(); ++c)
    if (cams[c].name == name) k = static_cast<int>(c);
  if (k < 0) throw UsageError("--anchor-image: no --source named '" + name + "'");
  if (!sol.cameras[k].solved)
    throw std::runtime_error("--anchor-image " + name + ": that camera was not solved, anchor with another");
  const cv::Mat image = cv::imread(image_path, cv::IMREAD_COLOR);
  if (image.empty()) throw std::runtime_error("--anchor-image '" + image_path + "' cannot be read as an image");
  calib::ExtrinsicInputs in;
  in.reference = calib::read_reference_points_file(args.get("anchor"));
  in.blobs = calib::default_reference_blob_params();
  in.tags = calib::default_tag_params();
  const auto anchor = calib::solve_camera_from_image("all", image, sol.cameras[k].calibration, in);
  return RigAnchor{anchor.pose.T_camera_map.inverse() * sol.cameras[k].T_ref_camera.inverse(),
                   {{"camera", name},
                    {"method", anchor.method},
                    {"rms_px", anchor.pose.rms_px},
                    {"centre_sd_m", std::sqrt(anchor.pose.centre_covariance.trace())},
                    {"notes", anchor.notes}}};
}

// The files: camera_info per solved camera and the extrinsics (map -> <camera>_optical) of all of
// them, in out_dir; returns the cameras' JSON and appends the paths written to files.
nlohmann::json write_rig_files(const calib::RigSolution& sol, const calib::TargetSpec& target, bool refine_intrinsics,
                               const Transform& T_map_ref, bool anchored, const std::string& out_dir,
                               std::vector<std::string>& files) {
  std::filesystem::create_directories(out_dir);
  std::vector<mcl::geometry::RigCamera> rig;
  std::vector<calib::ExtrinsicReport> report;
  nlohmann::json cameras_json = nlohmann::json::array();
  for (const auto& r : sol.cameras) {
    nlohmann::json cj = {{"name", r.name}, {"solved", r.solved}};
    if (!r.solved) {
      cj["error"] = r.error;
      cameras_json.push_back(cj);
      continue;
    }
    const std::string info_path = (std::filesystem::path(out_dir) / (r.name + ".yaml")).string();
    mcl::camera::write_camera_info_file(info_path, r.calibration);
    files.push_back(info_path);
    const mcl::geometry::RigCamera rc = calib::rig_camera_in_map(r, T_map_ref, r.name + "_optical");
    rig.push_back(rc);
    report.push_back({r.name, r.rms_px, r.views, "rig:" + target.to_string() + (anchored ? "+anchor" : ""),
                      r.translation_sd_m.norm()});
    cj.update({{"views", r.views},
               {"rejected_views", r.rejected_views},
               {"rms_px", r.rms_px},
               {"T_ref_cam", transform_json(r.T_ref_camera)},
               {"translation_sd_m", {r.translation_sd_m.x(), r.translation_sd_m.y(), r.translation_sd_m.z()}},
               {"rotation_sd_deg", {r.rotation_sd_deg.x(), r.rotation_sd_deg.y(), r.rotation_sd_deg.z()}},
               {"intrinsics", r.intrinsics_estimated ? "estimated" : (refine_intrinsics ? "given+refined" : "given")},
               {"camera_info", camera_info_json(r.calibration)}});
    if (anchored) cj["T_map_cam"] = transform_json(rc.view.T_map_camera);
    cameras_json.push_back(cj);
  }
  const std::string extrinsics_path = (std::filesystem::path(out_dir) / "extrinsics.yaml").string();
  calib::write_extrinsics_file(extrinsics_path, rig, report);
  files.push_back(extrinsics_path);
  return cameras_json;
}

int run(const ParsedArgs& args) {
  calib::TargetSpec target;
  calib::SyncSpec sync;
  try {
    target = calib::TargetSpec::parse(args.require("target"));
    sync = calib::SyncSpec::parse(args.get("sync", "index"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  std::map<std::string, mcl::camera::CameraCalibration> given;
  std::vector<CameraFrames> cams = source_cameras(args, given);
  if (args.has("anchor") != args.has("anchor-image")) throw UsageError("--anchor and --anchor-image go together");
  const std::string out_dir = args.get("out-dir", ".");

  const calib::TargetDetector detector(target);
  const double detect_s = detect_cameras(cams, detector);
  std::vector<calib::RigCameraInput> inputs;
  std::vector<calib::RigView> views;
  rig_inputs(cams, given, sync, inputs, views);

  calib::RigSolveOptions opt;
  opt.refine_intrinsics = args.flag("calibrate-intrinsics");
  const auto t1 = std::chrono::steady_clock::now();
  const auto sol = calib::solve_rig(inputs, views, target, opt);
  const double solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  for (const auto& e : sol.errors) std::cerr << "mcloc calibrate-rig: error: " << e << "\n";

  const std::optional<RigAnchor> anchor = anchor_rig(args, cams, sol);
  const Transform T_map_ref = anchor ? anchor->T_map_ref : Transform::Identity();
  std::vector<std::string> files;
  const nlohmann::json cameras_json =
      write_rig_files(sol, target, opt.refine_intrinsics, T_map_ref, anchor.has_value(), out_dir, files);

  nlohmann::json out = {{"ok", sol.errors.empty()},
                        {"reference", cams[sol.reference].name},
                        {"target", target.to_string()},
                        {"rms_px", sol.rms_px},
                        {"views", sol.instants},
                        {"cameras", cameras_json},
                        {"errors", sol.errors},
                        {"anchored", anchor.has_value()},
                        {"files", files},
                        {"detect_s", detect_s},
                        {"solve_s", solve_s}};
  if (anchor)
    out["anchor"] = anchor->json, out["T_map_ref"] = transform_json(T_map_ref);
  else
    out["note"] = "not anchored: extrinsics.yaml's map is the reference camera's optical frame";
  mcl::tools::emit(args, out);
  return sol.errors.empty() ? 0 : 3;
}

}  // namespace

MCLOC_COMMAND(
    {"calibrate-rig",
     "every camera's intrinsics and pose from a board waved through the room (chessboard, ChArUco, AprilGrid)",
     "--target SPEC --source NAME=PATH ... [--intrinsics NAME=cam.yaml ...] [--sync index|window:S|times:FILE.csv] "
     "[--calibrate-intrinsics] [--anchor points.yaml --anchor-image NAME=img] [--out-dir DIR] [--json]\n"
     "  SPEC: chessboard:COLSxROWS:SQUARE_M | charuco:COLSxROWS:SQUARE_M:MARKER_M:DICT[:inverted] |\n"
     "        aprilgrid:COLSxROWS:TAG_M:SPACING_RATIO\n"
     "  PATH: a video file (FFmpeg: mp4, mjpeg, ...) or a folder of images\n"
     "  Writes DIR/<NAME>.yaml (camera_info) per solved camera and DIR/extrinsics.yaml (lab.launch's\n"
     "  extrinsics_file). Exit 3 when some camera could not be solved (the others are written).",
     {{"target", "SPEC", "the waved board"},
      {"source", "NAME=PATH", "a camera's video file or image folder", true},
      {"intrinsics", "NAME=cam.yaml", "a camera's camera_info (otherwise estimated from its views)", true},
      {"sync", "MODE", "index (default), window:S (stamps within S seconds) or times:FILE.csv (camera,frame,time_s)"},
      {"calibrate-intrinsics", "", "refine every camera's intrinsics in the bundle adjustment"},
      {"anchor", "points.yaml", "reference points / floor board / tags file that defines map"},
      {"anchor-image", "NAME=img", "a still image of the anchor targets from camera NAME"},
      {"out-dir", "DIR", "where the files go (default .)"}},
     run});
