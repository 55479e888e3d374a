// rostest: the real mjpeg_camera executable against hostile input.
// - One corrupt JPEG (a bogus marker length) and one truncated frame (Content-Length larger than
//   the bytes sent) in a stream of good frames: neither goes out on image_raw/compressed or
//   image_raw, image_raw keeps flowing with the frames after them, and diagnostics count both.
// - set_camera_info: bad calibrations refused with the field named and the file untouched; a good
//   one saved with the previous file kept as .bak; kill -9 in a loop while saving never leaves a
//   partial or empty file.
// - Parameters: rate_limit_hz -15 or "fast" stop the node with a FATAL naming it and its range;
//   blob_detector without ~classes (or a string there) says why it stops.
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"

#include "../ingest/hostile_server.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/SetCameraInfo.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <mutex>
#include <random>
#include <sstream>

using namespace ingest_test;

namespace {

using Bytes = std::vector<uint8_t>;

Bytes encoded(uint8_t grey) {
  cv::Mat photo = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/baboon.jpg", cv::IMREAD_COLOR);
  cv::Mat frame;
  cv::resize(photo, frame, cv::Size(320, 240));
  frame = frame * 0.2 + cv::Scalar(grey, grey, grey) * 0.8;  // mean brightness tells the frames apart
  return mcl::ingest::JpegEncoder().encode(frame, 60);
}

// SOI..EOI and a right Content-Length, but the frame header's length field is bogus: libjpeg-turbo
// fails the header ("Bogus marker length").
Bytes corrupt_header(Bytes jpeg) {
  for (size_t i = 2; i + 3 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC0) {
      jpeg[i + 2] = 0x00;
      jpeg[i + 3] = 0x01;
      return jpeg;
    }
  }
  throw std::runtime_error("no SOF0 in the test JPEG");
}

bool spin_until(const std::function<bool()>& done, double timeout_s) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.01).sleep();
  }
  return done();
}

// Starts an executable of this package with ROS arguments; its stdout and stderr go to `log`.
pid_t start_node(const std::string& exe_name, const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string exe = std::string(MCL_BIN_DIR) + "/" + exe_name;
    std::vector<char*> argv{const_cast<char*>(exe.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

void stop_node(pid_t pid) {
  kill(pid, SIGINT);
  int status = 0;
  for (int i = 0; i < 100 && waitpid(pid, &status, WNOHANG) == 0; ++i) ros::WallDuration(0.05).sleep();
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
}

// Stops the node when the test leaves, also through a failed ASSERT (no orphan node keeps running).
struct NodeGuard {
  pid_t pid;
  ~NodeGuard() {
    if (pid > 0) stop_node(pid);
  }
};

// Exit status within timeout_s, or -1 if it is still running (then killed).
int exit_code_within(pid_t pid, double timeout_s) {
  int status = 0;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::WallTime::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    ros::WallDuration(0.05).sleep();
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string temp_dir() {
  std::string dir = std::string(::testing::TempDir()) + "/mcl_faults_" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0700);
  return dir;
}

double mean_grey(const sensor_msgs::Image& img) {
  cv::Mat m(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.data.data()), img.step);
  return cv::mean(m)[0];
}

mcl::camera::CameraCalibration calibration(double fx) {
  mcl::camera::CameraCalibration c;
  c.camera_name = "cam";
  c.width = 320;
  c.height = 240;
  c.K << fx, 0, 160, 0, fx, 120, 0, 0, 1;
  c.D = {0.01, -0.02, 0, 0, 0};
  c.set_monocular_projection();
  return c;
}

sensor_msgs::CameraInfo info_msg(const mcl::camera::CameraCalibration& c) {
  sensor_msgs::CameraInfo m;
  m.width = c.width;
  m.height = c.height;
  m.distortion_model = c.distortion_model;
  m.D = c.D;
  for (int i = 0; i < 9; ++i) m.K[i] = c.K(i / 3, i % 3);
  for (int i = 0; i < 9; ++i) m.R[i] = c.R(i / 3, i % 3);
  for (int i = 0; i < 12; ++i) m.P[i] = c.P(i / 4, i % 4);
  return m;
}

}  // namespace

TEST(MjpegCameraFaults, OneCorruptAndOneTruncatedFrameGoNowhereAndImagesKeepFlowing) {
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const Bytes dark = encoded(30), bright = encoded(220), corrupt = corrupt_header(encoded(120));
  Bytes truncated = encoded(160);
  const size_t truncated_announced = truncated.size();
  truncated.resize(truncated.size() / 2);
  std::atomic<bool> sent_faults{false};
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    // Dark frames until the test's subscriptions are up, then the two bad ones, then bright frames.
    for (int k = 0; k < 90 && !server.stopping(); ++k) {
      if (!send_all(fd, mjpeg_part(dark))) return;
      sleep_ms(33);
    }
    if (!send_all(fd, mjpeg_part(truncated, truncated_announced)) || !send_all(fd, mjpeg_part(corrupt))) return;
    sent_faults = true;
    while (!server.stopping() && send_all(fd, mjpeg_part(bright))) sleep_ms(33);
  });

  std::mutex mutex;
  std::vector<Bytes> compressed;
  std::vector<double> image_means;
  std::string counters;
  auto sub_c = nh.subscribe<sensor_msgs::CompressedImage>("/camf/image_raw/compressed", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> lock(mutex);
    compressed.push_back(m->data);
  });
  auto sub_i = nh.subscribe<sensor_msgs::Image>("/camf/image_raw", 100, [&](const auto& m) {
    std::lock_guard<std::mutex> lock(mutex);
    image_means.push_back(mean_grey(*m));
  });
  auto sub_d = nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10, [&](const auto& m) {
    for (const auto& s : m->status) {
      if (s.name.find("camf stream") == std::string::npos) continue;
      std::string c;
      for (const auto& kv : s.values) c += kv.key + "=" + kv.value + ";";
      std::lock_guard<std::mutex> lock(mutex);
      counters = c;
    }
  });
  const std::string log = temp_dir() + "/camf.log";
  const pid_t node = start_node(
      "mjpeg_camera", {"__name:=camf_driver", "__ns:=/camf", "_url:=" + server.url(), "_camera_name:=camf"}, log);
  NodeGuard guard{node};
  ASSERT_TRUE(spin_until(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        size_t bright_images = 0;
        for (double m : image_means) bright_images += m > 150 ? 1 : 0;
        return bright_images >= 10 && counters.find("undecodable frames=1;") != std::string::npos;
      },
      60.0))
      << "images " << image_means.size() << " sent_faults " << sent_faults << " counters " << counters << "\n"
      << read_text(log);
  stop_node(node);
  guard.pid = 0;
  std::lock_guard<std::mutex> lock(mutex);
  for (const Bytes& c : compressed) {
    EXPECT_NE(c, corrupt) << "the corrupt frame went out on image_raw/compressed";
    EXPECT_FALSE(c.size() == truncated.size() && std::equal(c.begin(), c.end(), truncated.begin()))
        << "the truncated frame went out on image_raw/compressed";
    EXPECT_TRUE(c == dark || c == bright);
  }
  EXPECT_NE(counters.find("content-length mismatches=1;"), std::string::npos) << counters;
  EXPECT_NE(counters.find("undecodable frames=1;"), std::string::npos) << counters;
  EXPECT_NE(counters.find("dropped parts=2;"), std::string::npos) << counters;
}

TEST(MjpegCameraFaults, SetCameraInfoRefusesBadCalibrationsAndSavesAtomically) {
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const std::string dir = temp_dir();
  const std::string path = dir + "/camc.yaml";
  std::remove((path + ".bak").c_str());
  mcl::camera::write_camera_info_file(path, calibration(300));
  std::remove((path + ".bak").c_str());
  const std::string original = read_text(path);
  HostileServer server([&](int fd, int) { read_request(fd); });  // the camera is not needed here
  const pid_t node = start_node("mjpeg_camera",
                                {"__name:=camc_driver", "__ns:=/camc", "_url:=" + server.url(), "_camera_name:=camc",
                                 "_camera_info_url:=file://" + path},
                                dir + "/camc.log");
  NodeGuard guard{node};
  ros::ServiceClient client = nh.serviceClient<sensor_msgs::SetCameraInfo>("/camc/set_camera_info");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(20))) << read_text(dir + "/camc.log");

  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    std::function<void(sensor_msgs::CameraInfo&)> spoil;
    std::string named;
  };
  const std::vector<Bad> bad = {
      {[&](auto& m) { m.K[0] = nan; }, "fx is not finite"},
      {[](auto& m) { m.K[4] = -1; }, "fy = -1"},
      {[](auto& m) { m.D.assign(100, 0.0); }, "takes 5, got 100"},
      {[](auto& m) { m.distortion_model = "rubbish"; }, "rubbish"},
      {[](auto& m) { m.width = m.height = 0; }, "image_width = 0"},
      {[](auto& m) { m.K[2] = 1e4; }, "cx"},
  };
  for (const Bad& b : bad) {
    sensor_msgs::SetCameraInfo srv;
    srv.request.camera_info = info_msg(calibration(400));
    b.spoil(srv.request.camera_info);
    ASSERT_TRUE(client.call(srv));
    EXPECT_FALSE(srv.response.success) << b.named;
    EXPECT_NE(srv.response.status_message.find(b.named), std::string::npos) << srv.response.status_message;
    EXPECT_EQ(read_text(path), original) << "a refused request changed the file";
  }
  sensor_msgs::SetCameraInfo srv;
  srv.request.camera_info = info_msg(calibration(400));
  ASSERT_TRUE(client.call(srv));
  EXPECT_TRUE(srv.response.success) << srv.response.status_message;
  EXPECT_DOUBLE_EQ(mcl::camera::read_camera_info_file(path).K(0, 0), 400);
  EXPECT_EQ(read_text(path + ".bak"), original);
}

TEST(MjpegCameraFaults, KillNineDuringSavesNeverLeavesAPartialFile) {
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const std::string dir = temp_dir();
  const std::string path = dir + "/camk.yaml";
  mcl::camera::write_camera_info_file(path, calibration(300));
  HostileServer server([&](int fd, int) { read_request(fd); });
  std::mt19937 rng(18);
  constexpr int kKills = 15;
  std::atomic<int> saves{0};
  for (int round = 0; round < kKills; ++round) {
    const pid_t node = start_node("mjpeg_camera",
                                  {"__name:=camk_driver", "__ns:=/camk", "_url:=" + server.url(), "_camera_name:=camk",
                                   "_camera_info_url:=file://" + path},
                                  dir + "/camk.log");
    NodeGuard guard{node};
    ASSERT_TRUE(ros::service::waitForService("/camk/set_camera_info", ros::Duration(20)))
        << read_text(dir + "/camk.log");
    ros::ServiceClient client = nh.serviceClient<sensor_msgs::SetCameraInfo>("/camk/set_camera_info");
    // Save as fast as the service answers on one thread while the node is killed at a random moment.
    std::atomic<bool> stop{false};
    std::thread saver([&] {
      for (int i = 0; !stop; ++i) {
        sensor_msgs::SetCameraInfo srv;
        srv.request.camera_info = info_msg(calibration(300 + (round * 1000 + i) % 500));
        if (!client.call(srv)) return;  // the node is gone
        if (!srv.response.success) {
          ADD_FAILURE() << srv.response.status_message;
          return;
        }
        ++saves;
      }
    });
    ros::WallDuration(std::uniform_real_distribution<double>(0.05, 0.4)(rng)).sleep();
    kill(node, SIGKILL);
    int status = 0;
    waitpid(node, &status, 0);
    guard.pid = 0;
    stop = true;
    saver.join();
    // Whatever the moment: the file and its .bak are whole calibrations.
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    ASSERT_GT(st.st_size, 0) << "round " << round;
    EXPECT_NO_THROW(mcl::camera::read_camera_info_file(path)) << "round " << round;
    if (saves > 0) {
      EXPECT_NO_THROW(mcl::camera::read_camera_info_file(path + ".bak")) << "round " << round;
    }
  }
  std::printf("[ measured ] %d kill -9 of mjpeg_camera during %d set_camera_info saves: never a partial file\n", kKills,
              saves.load());
  EXPECT_GT(saves, kKills) << "the loop did not save while killing";
}

TEST(MjpegCameraFaults, BadParametersStopTheNodeWithAFatalNamingThem) {
  const std::string dir = temp_dir();
  struct Case {
    std::string arg, named;
  };
  for (const Case& c :
       std::vector<Case>{{"_rate_limit_hz:=-15", "rate_limit_hz = -15 is out of range: valid is [0, 120]"},
                         {"_rate_limit_hz:=fast", "rate_limit_hz must be a number"},
                         {"_stall_timeout_s:=0", "stall_timeout_s = 0 is out of range"}}) {
    const std::string log = dir + "/bad_param.log";
    const pid_t node =
        start_node("mjpeg_camera", {"__name:=camp_driver", "__ns:=/camp", "_url:=http://127.0.0.1:9/", c.arg}, log);
    EXPECT_EQ(exit_code_within(node, 20), 1) << c.arg;
    const std::string out = read_text(log);
    EXPECT_NE(out.find("FATAL"), std::string::npos) << out;
    EXPECT_NE(out.find(c.named), std::string::npos) << out;
  }
}

TEST(MjpegCameraFaults, BlobDetectorWithoutClassesSaysWhy) {
  ros::NodeHandle nh;
  const std::string dir = temp_dir();
  nh.setParam("/blobs_string/blob_detector/classes", std::string("red"));
  struct Case {
    std::string ns, named;
  };
  for (const Case& c :
       std::vector<Case>{{"/blobs_none", "~classes is not set"}, {"/blobs_string", "must be a list of maps"}}) {
    const std::string log = dir + "/blob.log";
    const pid_t node = start_node("blob_detector", {"__name:=blob_detector", "__ns:=" + c.ns}, log);
    EXPECT_EQ(exit_code_within(node, 20), 1) << c.ns;
    const std::string out = read_text(log);
    EXPECT_NE(out.find(c.named), std::string::npos) << out;
  }
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "mjpeg_camera_faults_test");
  return RUN_ALL_TESTS();
}
