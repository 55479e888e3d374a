// End to end on the real-lab path (docs/first-real-lab.md) with a third-party camera server: the
// simulated lab rendered to JPEG files (`mcloc sim`), served as MJPEG over HTTP on 127.0.0.1 by
// ffmpeg (`-f mpjpeg -listen 1`), `roslaunch multicam_localization lab.launch` with a generated
// cameras.yaml, and the calibration step exactly as documented (`rosservice call
// /extrinsic_calibrator/calibrate "{}"`). Checked against the renderer's truth.json: the fixes'
// rate and error, tf map -> every camera, the diagnostics; then with the four servers out of step,
// the triangulator's asynchrony warning.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PointStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kCameras{"cam1", "cam2", "cam3", "cam4"};
constexpr int kFrames = 100;  // 10 s of the robot's path at 10 fps, looped by ffmpeg

// A child process in its own process group (roslaunch and ffmpeg), stopped with SIGINT, then SIGKILL.
class Child {
 public:
  Child() = default;
  explicit Child(const std::vector<std::string>& argv, const std::string& log_path) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) dup2(fd, 1), dup2(fd, 2);
      const int devnull = ::open("/dev/null", O_RDONLY);
      if (devnull >= 0) dup2(devnull, 0);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
    if (pid_ > 0) setpgid(pid_, pid_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  Child(Child&& o) noexcept : pid_(o.pid_) { o.pid_ = -1; }
  ~Child() { stop(); }
  bool running() const { return pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }
  void stop() {
    if (pid_ <= 0) return;
    kill(-pid_, SIGINT);
    for (int i = 0; i < 150 && waitpid(pid_, nullptr, WNOHANG) == 0; ++i) usleep(100000);
    kill(-pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

// A shell command's exit status and output.
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return {-1, ""};
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// A port the kernel considers free now (ffmpeg -listen needs a number; the race is accepted).
int free_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  close(s);
  return ntohs(a.sin_port);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Eigen::Vector3d vec(const nlohmann::json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

// The rendered lab, made once for both cases: frames, camera_info files, truth.json.
struct Renders {
  fs::path dir;
  nlohmann::json truth;
  std::vector<Eigen::Vector3d> marker_m;  // per frame
};
fs::path g_render_dir;  // removed at the end
const Renders& renders() {
  static Renders r = [] {
    Renders out;
    out.dir = fs::temp_directory_path() / ("mcl_real_lab_" + std::to_string(getpid()));
    fs::create_directories(out.dir);
    g_render_dir = out.dir;
    // The renderer as a user runs it; rosrun must find exactly one mcloc. Frame f of every camera
    // at the same instant (--timing synchronized): the servers replay them in step, and the
    // out-of-step case shifts whole frames.
    const auto [status, log] = run("rosrun multicam_localization mcloc sim --timing synchronized --out " +
                                   (out.dir / "frames").string() + " --frames " + std::to_string(kFrames) + " --json");
    EXPECT_EQ(status, 0) << log;
    out.truth = nlohmann::json::parse(slurp(out.dir / "frames" / "truth.json"));
    for (const auto& f : out.truth["frames"]) out.marker_m.push_back(vec(f["marker_m"]));
    return out;
  }();
  return r;
}

// cameras.yaml as docs/first-real-lab.md has the user write it, for servers on these ports.
fs::path write_cameras_yaml(const fs::path& path, const std::vector<int>& ports) {
  std::ofstream out(path);
  for (size_t i = 0; i < kCameras.size(); ++i) {
    const auto& c = kCameras[i];
    out << c << ":\n  mjpeg_camera:\n    camera_name: " << c << "\n    url: \"http://127.0.0.1:" << ports[i] << "/" << c
        << "\"\n    camera_info_url: \"file://" << (renders().dir / "frames" / (c + ".yaml")).string()
        << "\"\n    stall_timeout_s: 20.0\n";  // one ffmpeg sends nothing before all its streams have a client
  }
  return path;
}

std::vector<std::string> ffmpeg_input(const std::string& camera, int start_number) {
  return {"-re",
          "-stream_loop",
          "-1",
          "-framerate",
          "10",
          "-start_number",
          std::to_string(start_number),
          "-thread_queue_size",
          "64",
          "-i",
          (renders().dir / "frames" / camera / "%06d.jpg").string()};
}
std::vector<std::string> ffmpeg_output(const std::string& camera, int port) {
  // Without -content_type ffmpeg's HTTP server answers application/octet-stream.
  return {"-c:v",
          "copy",
          "-f",
          "mpjpeg",
          "-content_type",
          "multipart/x-mixed-replace;boundary=ffmpeg",
          "-listen",
          "1",
          "http://127.0.0.1:" + std::to_string(port) + "/" + camera};
}

// What the test watches: fixes, the newest status of every diagnostic, camera_info arrivals.
class Watch {
 public:
  explicit Watch(ros::NodeHandle& nh) {
    subs_.push_back(nh.subscribe("/position", 500, &Watch::on_fix, this));
    subs_.push_back(nh.subscribe("/diagnostics", 100, &Watch::on_diagnostics, this));
    for (const auto& c : kCameras) {
      subs_.push_back(nh.subscribe<sensor_msgs::CameraInfo>("/" + c + "/camera_info", 1, [this, c](const auto&) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++infos_[c];
      }));
    }
  }
  bool all_streaming() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& c : kCameras)
      if (infos_[c] < 5) return false;
    return true;
  }
  void start_window() {
    std::lock_guard<std::mutex> lock(mutex_);
    fixes_.clear();
    diagnostics_.clear();
    start_ = ros::WallTime::now();
  }
  double window_s() const { return (ros::WallTime::now() - start_).toSec(); }
  std::vector<Eigen::Vector3d> fixes() {
    std::lock_guard<std::mutex> lock(mutex_);
    return fixes_;
  }
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics() {
    std::lock_guard<std::mutex> lock(mutex_);
    return diagnostics_;
  }

 private:
  void on_fix(const geometry_msgs::PointStamped& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    fixes_.emplace_back(m.point.x, m.point.y, m.point.z);
  }
  void on_diagnostics(const diagnostic_msgs::DiagnosticArray& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : m.status) diagnostics_[s.name] = s;
  }
  std::vector<ros::Subscriber> subs_;
  std::mutex mutex_;
  std::vector<Eigen::Vector3d> fixes_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics_;
  std::map<std::string, int> infos_;
  ros::WallTime start_;
};

bool wait_for(const std::function<bool()>& ok, double timeout_s) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::WallTime::now() < end) {
    if (ok()) return true;
    ros::WallDuration(0.2).sleep();
  }
  return ok();
}

// lab.launch with the generated cameras.yaml, the sim's targets file, no wheels (fusion:=false).
Child launch_lab(const fs::path& cameras_yaml, const fs::path& extrinsics, const fs::path& log) {
  return Child({"roslaunch", "multicam_localization", "lab.launch", "cameras:=" + cameras_yaml.string(),
                "reference_points:=" + (fs::path(MCL_SOURCE_DIR) / "config/sim/reference_points.yaml").string(),
                "extrinsics_file:=" + extrinsics.string(), "fusion:=false"},
               log.string());
}

// The documented calibration step, retried while the calibrator has no image yet. Returns the
// answer as YAML (rosservice prints the response fields).
YAML::Node calibrate(std::string* transcript) {
  for (int attempt = 0; attempt < 10; ++attempt) {
    const auto [status, out] = run("rosservice call /extrinsic_calibrator/calibrate \"{}\"");
    *transcript += out;
    if (status == 0) {
      YAML::Node res = YAML::Load(out);
      if (res["success"] && res["success"].as<bool>()) return res;
    }
    ros::WallDuration(2.0).sleep();
  }
  return YAML::Node();
}

struct FixScore {
  size_t n = 0;
  double rms_m = 0, max_m = 0;
};
// Each fix against the nearest truth frame (the stamps are arrival times, so the frame is not known
// otherwise; consecutive frames are 2-5 cm apart along the path, far more than the bound checked).
FixScore score(const std::vector<Eigen::Vector3d>& fixes) {
  FixScore s;
  double ss = 0;
  for (const auto& f : fixes) {
    double best = 1e9;
    for (const auto& m : renders().marker_m) best = std::min(best, (f - m).norm());
    ss += best * best;
    s.max_m = std::max(s.max_m, best);
  }
  s.n = fixes.size();
  s.rms_m = s.n ? std::sqrt(ss / s.n) : 0.0;
  return s;
}

}  // namespace

// The executables rosrun resolves are the package's, once: the build workspace is not inside the
// package tree. calibrate_on_start gives up with a clear message when the service never appears.
TEST(RealLab, RosrunFindsOneCopyAndCalibrateOnStartTimesOut) {
  const auto [status, out] =
      run("rosrun multicam_localization calibrate_on_start.py _service:=/no_such_calibrator/calibrate _timeout_s:=2");
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("did not appear within 2 s"), std::string::npos) << out;
  EXPECT_EQ(out.find("non-unique"), std::string::npos) << out;
  EXPECT_EQ(out.find("File system loop"), std::string::npos) << out;
}

// A camera whose camera_info_url does not load streams, but its diagnostics warn and say why.
TEST(RealLab, MissingCameraInfoFileIsAWarning) {
  ros::NodeHandle nh;
  const auto& r = renders();
  const int port = free_port();
  std::vector<std::string> ff{"ffmpeg", "-nostdin", "-loglevel", "warning"};
  const auto in = ffmpeg_input("cam1", 0);
  const auto out = ffmpeg_output("lonely", port);
  ff.insert(ff.end(), in.begin(), in.end());
  ff.insert(ff.end(), out.begin(), out.end());
  Child server(ff, (r.dir / "ffmpeg_lonely.log").string());
  Child camera({"rosrun", "multicam_localization", "mjpeg_camera", "__ns:=/lonely", "_camera_name:=lonely",
                "_url:=http://127.0.0.1:" + std::to_string(port) + "/lonely",
                "_camera_info_url:=file://" + (r.dir / "no_such_dir/lonely.yaml").string()},
               (r.dir / "lonely.log").string());
  Watch watch(nh);
  diagnostic_msgs::DiagnosticStatus status;
  const bool seen = wait_for(
      [&] {
        for (const auto& [name, st] : watch.diagnostics())
          if (name.find("lonely stream") != std::string::npos && st.message.rfind("streaming", 0) == 0) {
            status = st;
            return true;
          }
        return false;
      },
      40);
  ASSERT_TRUE(seen) << slurp(r.dir / "lonely.log");
  EXPECT_EQ(status.level, diagnostic_msgs::DiagnosticStatus::WARN) << status.message;
  EXPECT_NE(status.message.find("does not load"), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("intrinsic"), std::string::npos) << status.message;
}

// Four ffmpeg streams in step (one process, one clock): calibrated by the documented service call,
// fixes at the cameras' rate near the truth, tf map -> camera near the truth, diagnostics OK.
TEST(RealLab, InStepCamerasCalibrateAndLocalize) {
  ros::NodeHandle nh;
  const auto& r = renders();
  ASSERT_EQ(r.marker_m.size(), static_cast<size_t>(kFrames));
  std::vector<int> ports;
  std::vector<std::string> ff{"ffmpeg", "-nostdin", "-loglevel", "warning"};
  for (const auto& c : kCameras) {
    const auto in = ffmpeg_input(c, 0);
    ff.insert(ff.end(), in.begin(), in.end());
  }
  for (size_t i = 0; i < kCameras.size(); ++i) {
    ports.push_back(free_port());
    const auto out = ffmpeg_output(kCameras[i], ports.back());
    ff.push_back("-map");
    ff.push_back(std::to_string(i) + ":v");
    ff.insert(ff.end(), out.begin(), out.end());
  }
  Child server(ff, (r.dir / "ffmpeg_in_step.log").string());
  const fs::path extrinsics = r.dir / "extrinsics_in_step.yaml";
  Watch watch(nh);
  Child lab =
      launch_lab(write_cameras_yaml(r.dir / "cameras_in_step.yaml", ports), extrinsics, r.dir / "lab_in_step.log");
  ASSERT_TRUE(wait_for([&] { return watch.all_streaming(); }, 60))
      << slurp(r.dir / "lab_in_step.log") << slurp(r.dir / "ffmpeg_in_step.log");
  std::string transcript;
  const YAML::Node res = calibrate(&transcript);
  ASSERT_TRUE(res) << transcript << slurp(r.dir / "lab_in_step.log");
  std::printf("calibration answer:\n%s\n", YAML::Dump(res).c_str());
  ASSERT_EQ(res["camera_names"].size(), 4u);
  EXPECT_EQ(res["camera_centre_sd_m"].size(), 4u);
  EXPECT_TRUE(res["warnings"].size() == 0) << transcript;
  // The saved file names the cameras and reports the quality.
  const std::string saved = slurp(extrinsics);
  for (const auto& c : kCameras) EXPECT_NE(saved.find("camera_name: " + c), std::string::npos) << saved;
  EXPECT_NE(saved.find("centre_sd_m"), std::string::npos);
  EXPECT_NE(saved.find("reference_fit:"), std::string::npos);

  // tf map -> <camera>_optical against the renderer's cameras.
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  for (size_t i = 0; i < kCameras.size(); ++i) {
    const auto& tc = r.truth["cameras"][i];
    ASSERT_EQ(tc["name"].get<std::string>(), kCameras[i]);
    geometry_msgs::TransformStamped tf;
    ASSERT_NO_THROW(tf = buffer.lookupTransform("map", kCameras[i] + "_optical", ros::Time(0), ros::Duration(5)));
    const Eigen::Vector3d t(tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z);
    const auto& q = tc["T_map_camera"]["quaternion_xyzw"];
    const Eigen::Quaterniond q_truth(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
    const Eigen::Quaterniond q_est(tf.transform.rotation.w, tf.transform.rotation.x, tf.transform.rotation.y,
                                   tf.transform.rotation.z);
    const double centre_mm = (t - vec(tc["T_map_camera"]["translation"])).norm() * 1e3;
    const double rot_deg = q_truth.angularDistance(q_est) * 180.0 / M_PI;
    std::printf("%s: centre %.2f mm, rotation %.3f deg from the truth\n", kCameras[i].c_str(), centre_mm, rot_deg);
    EXPECT_LT(centre_mm, 10.0) << kCameras[i];
    EXPECT_LT(rot_deg, 0.2) << kCameras[i];
  }

  // base_link -> marker from config/robot.yaml, the robot the simulator renders.
  geometry_msgs::TransformStamped marker;
  ASSERT_NO_THROW(marker = buffer.lookupTransform("base_link", "marker", ros::Time(0), ros::Duration(5)));
  EXPECT_NEAR(marker.transform.translation.z, r.truth["robot"]["marker_height_m"].get<double>(), 1e-6);
  EXPECT_NEAR(std::hypot(marker.transform.translation.x, marker.transform.translation.y), 0.0, 1e-6);
  double marker_radius_m = -1;
  EXPECT_TRUE(nh.getParam("/triangulator/marker_radius_m", marker_radius_m));
  EXPECT_NEAR(marker_radius_m, r.truth["robot"]["marker_radius_m"].get<double>(), 1e-9);

  ros::WallDuration(3.0).sleep();  // the triangulator picks up the new tf
  watch.start_window();
  ros::WallDuration(20.0).sleep();
  const auto fixes = watch.fixes();
  const double rate_hz = fixes.size() / watch.window_s();
  const auto s = score(fixes);
  std::printf("in step: %zu fixes in %.1f s (%.2f Hz), error to the nearest truth frame: rms %.2f mm, max %.2f mm\n",
              fixes.size(), watch.window_s(), rate_hz, s.rms_m * 1e3, s.max_m * 1e3);
  EXPECT_GT(rate_hz, 7.0);   // 10 fps cameras; the marker is hidden from some cameras now and then
  EXPECT_LT(rate_hz, 12.0);  // a late frame can make a second, partial group of the same instant
  EXPECT_LT(s.rms_m, 0.005);
  EXPECT_LT(s.max_m, 0.025);
  const auto diags = watch.diagnostics();
  int named = 0;
  for (const auto& [name, st] : diags) {
    std::printf("diagnostics %-55s level %d: %s\n", name.c_str(), st.level, st.message.c_str());
    EXPECT_EQ(st.level, diagnostic_msgs::DiagnosticStatus::OK) << name << ": " << st.message;
    named += name.find("triangulator") != std::string::npos || name.find("extrinsic_calibrator") != std::string::npos ||
             name.find("stream") != std::string::npos;
  }
  EXPECT_GE(named, 6) << "expected the triangulator, the calibrator and the 4 cameras";
}

// A real lab's setup: four ffmpeg servers started separately, 3-4 frames apart, no X-Timestamp. The
// calibration still works (the targets do not move) but the triangulator must say the fixes
// combine frames of different times.
TEST(RealLab, OutOfStepCamerasAreWarnedAbout) {
  ros::NodeHandle nh;
  const auto& r = renders();
  std::vector<int> ports;
  std::vector<Child> servers;
  const std::vector<int> offsets{0, 3, 7, 10};
  for (size_t i = 0; i < kCameras.size(); ++i) {
    ports.push_back(free_port());
    std::vector<std::string> ff{"ffmpeg", "-nostdin", "-loglevel", "warning"};
    const auto in = ffmpeg_input(kCameras[i], offsets[i]);
    const auto out = ffmpeg_output(kCameras[i], ports.back());
    ff.insert(ff.end(), in.begin(), in.end());
    ff.insert(ff.end(), out.begin(), out.end());
    servers.emplace_back(ff, (r.dir / ("ffmpeg_" + kCameras[i] + ".log")).string());
  }
  Watch watch(nh);
  Child lab = launch_lab(write_cameras_yaml(r.dir / "cameras_out_of_step.yaml", ports),
                         r.dir / "extrinsics_out_of_step.yaml", r.dir / "lab_out_of_step.log");
  ASSERT_TRUE(wait_for([&] { return watch.all_streaming(); }, 60)) << slurp(r.dir / "lab_out_of_step.log");
  std::string transcript;
  ASSERT_TRUE(calibrate(&transcript)) << transcript;
  ros::WallDuration(3.0).sleep();
  watch.start_window();
  std::string message;
  const bool warned = wait_for(
      [&] {
        for (const auto& [name, st] : watch.diagnostics())
          if (name.find("triangulator") != std::string::npos && st.level == diagnostic_msgs::DiagnosticStatus::WARN &&
              st.message.find("out of step") != std::string::npos) {
            message = st.message;
            return true;
          }
        return false;
      },
      30);
  const auto s = score(watch.fixes());
  std::printf("out of step: %zu fixes, error to the nearest truth frame: rms %.2f mm, max %.2f mm\n", s.n,
              s.rms_m * 1e3, s.max_m * 1e3);
  for (const auto& [name, st] : watch.diagnostics())
    if (name.find("triangulator") != std::string::npos) std::printf("triangulator: %s\n", st.message.c_str());
  EXPECT_TRUE(warned);
  EXPECT_NE(message.find("of the last"), std::string::npos) << message;
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "real_lab_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  std::error_code ec;
  if (!g_render_dir.empty() && getenv("MCL_KEEP_TEST_FILES") == nullptr) fs::remove_all(g_render_dir, ec);
  return result;
}
