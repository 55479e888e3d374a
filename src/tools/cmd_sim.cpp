// mcloc sim: render the simulated lab to files (JPEG per camera and frame, camera_info YAMLs,
// truth.json) or serve it as MJPEG over HTTP on 127.0.0.1 without ROS.
#include "command.hpp"
#include "lab_args.hpp"

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"
#include "multicam_localization/io/atomic_file.hpp"
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/sim/truth.hpp"
#include "multicam_localization/sim/waved_board.hpp"

#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

namespace fs = std::filesystem;

namespace {

mcl::sim::LabParams config_from_args(const mcl::tools::ParsedArgs& args, double fps) {
  auto cfg = mcl::tools::default_lab_from_args(args);
  cfg.fps = fps;
  mcl::tools::apply_lab_args(args, cfg);
  cfg.render.jpeg_quality = static_cast<int>(args.get_int("quality", cfg.render.jpeg_quality));
  cfg.render.noise_sigma = args.get_double("noise", cfg.render.noise_sigma);
  cfg.render.exposure_s = args.get_double("exposure", cfg.render.exposure_s);
  if (args.flag("undistorted")) {
    for (auto& c : cfg.cameras) c.D.assign(5, 0.0);
  }
  return cfg;
}

void write_binary(const fs::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

// Serves every camera as MJPEG on 127.0.0.1 in real time until SIGINT/SIGTERM or --duration.
int serve(const mcl::tools::ParsedArgs& args, const mcl::sim::Lab& lab, double fps) {
  const long base_port = args.get_int("port", 0);
  const double duration = args.get_double("duration", 0.0);
  if (base_port < 0 || base_port > 65535 - lab.num_cameras())
    throw mcl::tools::UsageError("--port must be 0 (free ports) or a port number");
  std::vector<std::unique_ptr<mcl::ingest::MjpegServer>> servers;
  nlohmann::json streams = nlohmann::json::array();
  for (int i = 0; i < lab.num_cameras(); ++i) {
    mcl::ingest::MjpegServerOptions opt;
    opt.port = base_port > 0 ? static_cast<int>(base_port) + i : 0;
    servers.push_back(std::make_unique<mcl::ingest::MjpegServer>(opt));
    streams.push_back({{"camera", lab.camera_name(i)},
                       {"port", servers.back()->port()},
                       {"stream_url", servers.back()->stream_url()},
                       {"snapshot_url", servers.back()->snapshot_url()}});
  }
  mcl::tools::emit(args, {{"serving", streams}, {"fps", fps}, {"seed", lab.seed()}});
  std::cout.flush();
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // Each camera exposes at its own instants (the lab's timing); a frame is rendered at its exposure
  // and published when it arrives, stamped in the camera's clock (no X-Timestamp if it sends none).
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  mcl::sim::ExposureClock clock(lab.camera_timing(), lab.seed());
  std::multimap<double, std::pair<mcl::sim::FrameEvent, std::vector<uint8_t>>> pending;  // by arrival
  while (!g_stop) {
    const double t = elapsed();
    if (duration > 0.0 && t > duration) break;
    if (!pending.empty() && pending.begin()->first <= t) {
      const auto& [e, jpeg] = pending.begin()->second;
      servers[static_cast<size_t>(e.camera)]->publish(jpeg,
                                                      e.camera_stamp_s ? *e.camera_stamp_s : mcl::ingest::kNoTimestamp);
      pending.erase(pending.begin());
      continue;
    }
    if (clock.next().exposure_s <= t) {
      // Far behind (a stalled machine): resume at the present instead of serving the past.
      if (t - clock.next().exposure_s > 1.0) {
        clock.skip_before(t);
        continue;
      }
      const mcl::sim::FrameEvent e = clock.pop();
      if (!e.dropped) pending.emplace(e.arrival_s, std::make_pair(e, lab.render_jpeg(e.camera, e.exposure_s)));
      continue;
    }
    double wake = clock.next().exposure_s;
    if (!pending.empty()) wake = std::min(wake, pending.begin()->first);
    std::this_thread::sleep_for(std::chrono::duration<double>(std::clamp(wake - t, 0.0005, 0.05)));
  }
  for (auto& s : servers) s->stop();
  return 0;
}

// Each camera's camera_info YAML and folder under `out`, its timing into truth["camera_timing"],
// and the index of its first frame exposed at or after `start`.
std::vector<int64_t> write_cameras(const mcl::sim::Lab& lab, const fs::path& out, double start, nlohmann::json& truth) {
  nlohmann::json timing = nlohmann::json::array();
  std::vector<int64_t> first_index;
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const std::string name = lab.camera_name(i);
    fs::create_directories(out / name);
    mcl::camera::write_camera_info_file((out / (name + ".yaml")).string(), lab.calibration(i));
    truth["cameras"][static_cast<size_t>(i)]["camera_info_file"] = name + ".yaml";
    const auto& ct = lab.camera_timing()[static_cast<size_t>(i)];
    timing.push_back({{"camera", name},
                      {"period_s", ct.period_s()},
                      {"phase_s", ct.phase_s},
                      {"rate_drift", ct.rate_drift},
                      {"sends_timestamp", ct.sends_timestamp},
                      {"stamp_offset_s", ct.stamp_offset_s},
                      {"stamp_drift", ct.stamp_drift},
                      {"latency_mean_s", ct.latency_mean_s},
                      {"latency_jitter_s", ct.latency_jitter_s},
                      {"drop_probability", ct.drop_probability}});
    // Tolerance: a --start on the frame grid must not skip the frame exposed exactly there.
    first_index.push_back(mcl::sim::first_frame_at_or_after(ct, start - 1e-9));
  }
  truth["timing"] = mcl::sim::name_of(lab.config().timing);
  truth["camera_timing"] = timing;
  return first_index;
}

// Renders and writes the frames (JPEG, optionally PNG) and keeps count of what it wrote.
struct FrameWriter {
  const mcl::sim::Lab& lab;
  fs::path out;
  bool png = false;
  const std::optional<mcl::sim::WavedBoard>& board;
  std::string frame_times = "camera,frame,time_s\n";  // with a waved board: frame_times.csv
  size_t bytes = 0, written = 0;

  // Frame f of camera i, exposed as `e` says: its truth entry (with "image": its file, or null
  // for a dropped frame, which never reaches the host).
  nlohmann::json write(int i, const mcl::sim::FrameEvent& e, long f) {
    const Eigen::Vector3d marker = lab.marker_position(e.exposure_s);
    nlohmann::json cf = {
        {"camera", lab.camera_name(i)},
        {"index", e.index},
        {"exposure_s", e.exposure_s},
        {"arrival_s", e.arrival_s},
        {"camera_stamp_s", e.camera_stamp_s ? nlohmann::json(*e.camera_stamp_s) : nlohmann::json(nullptr)},
        {"dropped", e.dropped},
        {"marker_m", {marker.x(), marker.y(), marker.z()}},
        {"marker_visible", lab.marker_visible(i, e.exposure_s)},
        {"image", nullptr}};
    if (e.dropped) return cf;
    char stem[32];
    std::snprintf(stem, sizeof(stem), "%06ld", f);
    cv::Mat img = lab.render(i, e.exposure_s);
    if (board) {
      board->draw(i, e.exposure_s, img);
      const auto T = board->T_map_board(e.exposure_s);
      const Eigen::Quaterniond q(T.linear());
      cf["T_map_board"] = {{"translation", {T.translation().x(), T.translation().y(), T.translation().z()}},
                           {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
      char line[96];
      std::snprintf(line, sizeof(line), "%s,%ld,%.6f\n", lab.camera_name(i).c_str(), f, e.exposure_s);
      frame_times += line;
    }
    const auto jpeg = lab.encode_jpeg(img);
    bytes += jpeg.size();
    ++written;
    const std::string rel = lab.camera_name(i) + "/" + stem + ".jpg";
    write_binary(out / rel, jpeg);
    if (png) cv::imwrite((out / (lab.camera_name(i) + "/" + stem + ".png")).string(), img);
    cf["image"] = rel;
    return cf;
  }
};

// Wheel ticks at 50 Hz from start to end (as sim_lab publishes them).
nlohmann::json wheel_ticks_json(const mcl::sim::Lab& lab, double start, double end) {
  nlohmann::json ticks = nlohmann::json::array();
  for (long k = 0;; ++k) {
    const double t = start + k / 50.0;
    if (t > end + 1e-9) break;
    const auto w = lab.wheel_ticks(t);
    ticks.push_back({{"t_s", t}, {"left", w.left}, {"right", w.right}});
  }
  return ticks;
}

// Frame f (0..frames-1) of every camera at its own exposure, rendered and written; returns the
// frames' truth entries and sets last_exposure to the latest exposure.
nlohmann::json write_frames(const mcl::sim::Lab& lab, FrameWriter& writer, const std::vector<int64_t>& first_index,
                            long frames, double start, double fps, double& last_exposure) {
  nlohmann::json frame_list = nlohmann::json::array();
  for (long f = 0; f < frames; ++f) {
    const double t = start + static_cast<double>(f) / fps;
    nlohmann::json ft = mcl::sim::frame_truth_json(lab, t);
    ft["index"] = f;
    nlohmann::json images = nlohmann::json::array();
    nlohmann::json camera_frames = nlohmann::json::array();
    for (int i = 0; i < lab.num_cameras(); ++i) {
      // Frame f of each camera, at that camera's own exposure instant (t_s above is the nominal time).
      const mcl::sim::FrameEvent e = lab.frame_event(i, first_index[static_cast<size_t>(i)] + f);
      last_exposure = std::max(last_exposure, e.exposure_s);
      nlohmann::json cf = writer.write(i, e, f);
      images.push_back(cf["image"]);
      camera_frames.push_back(cf);
    }
    ft["images"] = images;
    ft["camera_frames"] = camera_frames;
    frame_list.push_back(ft);
  }
  return frame_list;
}

int run_sim(const mcl::tools::ParsedArgs& args) {
  const long frames = args.get_int("frames", 10);
  const double fps = args.get_double("fps", 10.0);
  const long seed = args.get_int("seed", 1);
  const double start = args.get_double("start", 0.0);
  if (frames < 1) throw mcl::tools::UsageError("--frames must be >= 1");
  if (!(fps > 0.0 && fps <= 100.0)) throw mcl::tools::UsageError("--fps must be in (0, 100]");
  if (!(start >= 0.0)) throw mcl::tools::UsageError("--start must be >= 0");
  if (seed < 0) throw mcl::tools::UsageError("--seed must be >= 0");
  if (args.flag("serve")) {
    if (!(fps <= 30.0)) throw mcl::tools::UsageError("--serve: --fps must be at most 30");
    const mcl::sim::Lab lab(config_from_args(args, fps), static_cast<uint64_t>(seed));
    return serve(args, lab, fps);
  }
  if (!args.has("out")) throw mcl::tools::UsageError("give --out DIR (or --serve)");
  const fs::path out = args.get("out");
  const mcl::sim::Lab lab(config_from_args(args, fps), static_cast<uint64_t>(seed));
  std::optional<mcl::sim::WavedBoard> board;  // a person waving a calibration board (rig calibration)
  if (args.has("waved-board")) {
    mcl::sim::WavedBoardParams bc;
    if (args.get("waved-board") != "default") bc.target = args.get("waved-board");
    try {
      board.emplace(lab, bc);
    } catch (const std::invalid_argument& e) {
      throw mcl::tools::UsageError(std::string("--waved-board: ") + e.what());
    }
  }
  fs::create_directories(out);
  nlohmann::json truth = mcl::sim::static_truth_json(lab);
  const std::vector<int64_t> first_index = write_cameras(lab, out, start, truth);
  FrameWriter writer{lab, out, args.flag("png"), board};
  double last_exposure = start;
  const nlohmann::json frame_list = write_frames(lab, writer, first_index, frames, start, fps, last_exposure);
  truth["fps"] = fps;
  truth["frames"] = frame_list;
  if (board) {
    truth["waved_board"] = board->target().to_string();
    mcl::io::write_file_atomically((out / "frame_times.csv").string(), writer.frame_times);
  }
  truth["wheel_ticks"] =
      wheel_ticks_json(lab, start, std::max(start + static_cast<double>(frames - 1) / fps, last_exposure));
  mcl::io::write_file_atomically((out / "truth.json").string(), truth.dump(1));
  const size_t written = writer.written;
  mcl::tools::emit(
      args, {{"out", out.string()},
             {"cameras", lab.num_cameras()},
             {"frames", frames},
             {"seed", seed},
             {"fps", fps},
             {"timing", mcl::sim::name_of(lab.config().timing)},
             {"frames_dropped", static_cast<size_t>(frames * lab.num_cameras()) - written},
             {"jpeg_bytes_mean", written ? static_cast<double>(writer.bytes) / static_cast<double>(written) : 0.0},
             {"truth", (out / "truth.json").string()}});
  return 0;
}

MCLOC_COMMAND(
    {"sim", "render the simulated lab to JPEG files + truth.json (or serve it as MJPEG with --serve)",
     std::string("--out DIR [--frames N] [--seed S] [--fps F] [--start T] [--quality Q] [--noise SIGMA] [--exposure S] "
                 "[--undistorted] [--png] [--waved-board SPEC] ") +
         mcl::tools::kLabArgsUsage +
         " [--json]  |  --serve [--port P] [--duration S] [--fps F] [--seed S] [--timing NAME] [--speed-mps V]",
     mcl::tools::with_lab_args(
         {{"out", "DIR",
           "output directory (created): <camera>/NNNNNN.jpg (frame N of each camera, at its own "
           "exposure; none for a dropped frame), <camera>.yaml, truth.json (with each frame's "
           "exposure_s, arrival_s, camera_stamp_s, dropped under frames[].camera_frames)"},
          {"frames", "N", "frames per camera (default 10)"},
          {"seed", "S", "random seed (default 1); the same seed gives byte-identical frames"},
          {"fps", "F", "frame rate, sets the frame times (default 10)"},
          {"start", "T", "time of the first frame in s (default 0): each camera's first frame exposed at or after T"},
          {"quality", "Q", "JPEG quality 1..100 (default 10, as in the lab)"},
          {"noise", "SIGMA", "sensor noise sigma in grey levels (default 2; 0 = none)"},
          {"exposure", "S", "motion blur exposure time in s (default 0 = none)"},
          {"undistorted", "", "cameras without lens distortion"},
          {"png", "", "also write lossless PNG copies of the frames"},
          {"waved-board", "SPEC",
           "a person waves a calibration board (rig target SPEC, or 'default' for a 7x5 ChArUco) "
           "through the room: its pose goes in truth.json, frame times in frame_times.csv"},
          {"serve", "",
           "serve the cameras as MJPEG on 127.0.0.1 in real time (prints the URLs) instead of writing files"},
          {"port", "P", "--serve: first port (camera i on P + i); default 0 = free ports"},
          {"duration", "S", "--serve: stop after S seconds (default: run until Ctrl-C)"}}),
     run_sim});

}  // namespace
