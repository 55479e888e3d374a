// mcloc sim: the files it writes agree with the core's truth, and --serve answers over real HTTP.
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <curl/curl.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <cstdio>
#include <set>

#include <filesystem>
#include <fstream>
#include <sstream>
#include "../common/run_mcloc.hpp"

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(SimTool, OutWritesFramesCameraInfoAndTruthThatMatchTheCore) {
  const fs::path dir = fs::temp_directory_path() / ("mcl_sim_tool_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  // Synchronized cameras: every camera's frame f is exposed at f / fps, exactly.
  const std::string args = "sim --out " + dir.string() + " --frames 3 --seed 9 --fps 5 --timing synchronized --json";
  ASSERT_EQ(run_mcloc(args).exit_code, 0) << args;
  const auto truth = nlohmann::json::parse(slurp(dir / "truth.json"));
  ASSERT_EQ(truth.at("frames").size(), 3u);
  ASSERT_EQ(truth.at("cameras").size(), 4u);
  EXPECT_EQ(truth.at("seed").get<int>(), 9);
  mcl::sim::LabParams sync = mcl::sim::LabParams::default_lab();
  sync.timing = mcl::sim::TimingPreset::kSynchronized;
  sync.fps = 5.0;
  const mcl::sim::Lab lab(sync, 9);
  for (int i = 0; i < 4; ++i) {
    const auto& cam = truth["cameras"][static_cast<size_t>(i)];
    const auto calib =
        mcl::camera::read_camera_info_file((dir / cam.at("camera_info_file").get<std::string>()).string());
    EXPECT_TRUE(calib.K.isApprox(lab.calibration(i).K));
    EXPECT_EQ(calib.D, lab.calibration(i).D);
    const auto& t = cam.at("T_map_camera").at("translation");
    EXPECT_NEAR(t[2].get<double>(), lab.T_map_camera(i).translation().z(), 1e-12);
  }
  for (size_t f = 0; f < 3; ++f) {
    const auto& fr = truth["frames"][f];
    const double t = fr.at("t_s").get<double>();
    EXPECT_NEAR(t, f / 5.0, 1e-12);
    EXPECT_NEAR(fr["marker_m"][0].get<double>(), lab.marker_position(t).x(), 1e-12);
    EXPECT_EQ(fr["wheel_ticks"]["left"].get<int32_t>(), lab.wheel_ticks(t).left);
    // The written JPEG is byte-identical to the core's render of that camera and time.
    const std::string jpeg = slurp(dir / fr["images"][1].get<std::string>());
    const auto expected = lab.render_jpeg(1, t);
    EXPECT_EQ(std::vector<uint8_t>(jpeg.begin(), jpeg.end()), expected);
  }
  // Ticks at 50 Hz over the 0.4 s the frames span: 21 samples.
  EXPECT_EQ(truth.at("wheel_ticks").size(), 21u);
  fs::remove_all(dir);
  fs::remove(dir.string() + ".json");
}

// Free-running cameras (the default): frame f of each camera is rendered at that camera's own
// exposure, truth.json carries each frame's exposure, arrival and camera stamp as the core's timing
// model gives them, and a dropped frame has no file.
TEST(SimTool, FreeRunningFramesAreRenderedAtEachCamerasOwnExposure) {
  const fs::path dir = fs::temp_directory_path() / ("mcl_sim_tool_fr_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string args = "sim --out " + dir.string() + " --frames 4 --seed 3 --start 1.0 --speed-mps 0.5 --json";
  ASSERT_EQ(run_mcloc(args).exit_code, 0) << args;
  const auto truth = nlohmann::json::parse(slurp(dir / "truth.json"));
  EXPECT_EQ(truth.at("timing").get<std::string>(), "free-running");
  mcl::sim::LabParams cfg = mcl::sim::LabParams::default_lab();
  cfg.set_path_speed(0.5);
  const mcl::sim::Lab lab(cfg, 3);
  ASSERT_EQ(truth.at("camera_timing").size(), 4u);
  std::set<double> exposures;
  for (size_t f = 0; f < 4; ++f) {
    const auto& frames = truth["frames"][f].at("camera_frames");
    ASSERT_EQ(frames.size(), 4u);
    for (int c = 0; c < 4; ++c) {
      const auto& cf = frames[static_cast<size_t>(c)];
      const auto e = lab.frame_event(c, cf.at("index").get<int64_t>());
      EXPECT_EQ(cf.at("exposure_s").get<double>(), e.exposure_s);
      EXPECT_GE(e.exposure_s, 1.0);
      EXPECT_LT(e.exposure_s, 1.0 + 0.4 + 0.1);
      EXPECT_EQ(cf.at("arrival_s").get<double>(), e.arrival_s);
      EXPECT_EQ(cf.at("dropped").get<bool>(), e.dropped);
      EXPECT_EQ(cf.at("camera_stamp_s").is_null(), c == 1) << "cam2 sends no timestamp";
      if (e.camera_stamp_s) EXPECT_EQ(cf.at("camera_stamp_s").get<double>(), *e.camera_stamp_s);
      EXPECT_NEAR(cf.at("marker_m")[0].get<double>(), lab.marker_position(e.exposure_s).x(), 1e-12);
      exposures.insert(e.exposure_s);
      if (e.dropped) {
        EXPECT_TRUE(cf.at("image").is_null());
        continue;
      }
      const std::string jpeg = slurp(dir / cf.at("image").get<std::string>());
      EXPECT_EQ(std::vector<uint8_t>(jpeg.begin(), jpeg.end()), lab.render_jpeg(c, e.exposure_s));
    }
  }
  EXPECT_EQ(exposures.size(), 16u) << "free-running cameras never expose together";
  fs::remove_all(dir);
  fs::remove(dir.string() + ".json");
  // A bad option value is a usage error (exit 2) with the valid values.
  const McLocRun bad = run_mcloc("sim --out " + dir.string() + " --timing free_running", McLocStderr::kMerge);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.out.find("synchronized"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(dir));
}

// --robot: the simulated robot's drive from a robot.yaml, the file the nodes read.
TEST(SimTool, RobotComesFromTheRobotYamlGiven) {
  const fs::path dir = fs::temp_directory_path() / ("mcl_sim_robot_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string yaml = slurp(fs::path(MCL_SOURCE_DIR) / "config" / "robot.yaml");
  const std::string key = "wheel_radius_m: 0.035";
  ASSERT_NE(yaml.find(key), std::string::npos);
  yaml.replace(yaml.find(key), key.size(), "wheel_radius_m: 0.04");
  std::ofstream(dir / "robot.yaml") << yaml;
  const std::string args = "sim --out " + (dir / "out").string() + " --frames 1 --timing synchronized --robot " +
                           (dir / "robot.yaml").string() + " --json";
  ASSERT_EQ(run_mcloc(args).exit_code, 0) << args;
  const auto truth = nlohmann::json::parse(slurp(dir / "out" / "truth.json"));
  EXPECT_DOUBLE_EQ(truth.at("robot").at("wheel_radius_m").get<double>(), 0.04);
  EXPECT_DOUBLE_EQ(truth.at("robot").at("axle_length_m").get<double>(), 0.235);
  // A file that does not load is a usage error naming the option.
  std::ofstream(dir / "bad.yaml") << "wheel_radius_m: [";
  const McLocRun bad = run_mcloc("sim --out " + (dir / "out2").string() + " --robot " + (dir / "bad.yaml").string(),
                                 McLocStderr::kMerge);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.out.find("--robot"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(dir / "out2"));
  fs::remove_all(dir);
}

size_t on_data(char* data, size_t size, size_t n, void* user) {
  static_cast<std::string*>(user)->append(data, size * n);
  return size * n;
}

TEST(SimTool, ServeAnswersSnapshotsOverHttp) {
  FILE* pipe = start_mcloc("sim --serve --duration 6 --fps 5 --json");
  ASSERT_NE(pipe, nullptr);
  // The URLs come first, as one JSON object.
  std::string text;
  char buf[512];
  int depth = 0;
  bool started = false;
  while (fgets(buf, sizeof(buf), pipe)) {
    text += buf;
    for (const char* p = buf; *p; ++p) {
      if (*p == '{') {
        ++depth;
        started = true;
      }
      if (*p == '}') --depth;
    }
    if (started && depth == 0) break;
  }
  const auto info = nlohmann::json::parse(text);
  ASSERT_EQ(info.at("serving").size(), 4u);
  const std::string url = info["serving"][2]["snapshot_url"].get<std::string>();
  EXPECT_EQ(url.rfind("http://127.0.0.1:", 0), 0u);
  std::string body;
  long status = 0;
  for (int attempt = 0; attempt < 50 && body.size() < 1000; ++attempt) {  // the first frame may still be rendering
    body.clear();
    CURL* curl = curl_easy_init();
    curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
    curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, 5000L);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_perform(curl);
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
    curl_easy_cleanup(curl);
    if (body.size() < 1000) usleep(200000);
  }
  const cv::Mat img = cv::imdecode(std::vector<uint8_t>(body.begin(), body.end()), cv::IMREAD_COLOR);
  EXPECT_EQ(status, 200);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1280);
  EXPECT_EQ(img.rows, 720);
  // --duration ends the server by itself; pclose waits for it and returns its exit status.
  std::string rest;
  while (fgets(buf, sizeof(buf), pipe)) rest += buf;
  EXPECT_EQ(pclose(pipe), 0);
}

}  // namespace
