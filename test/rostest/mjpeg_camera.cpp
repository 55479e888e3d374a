// rostest for mjpeg_camera: an MjpegServer in this process serves real JPEG frames on 127.0.0.1;
// the real mjpeg_camera executable (started here as a child process) must publish them on
// image_raw/compressed (bytes unchanged), image_raw (bgr8) and camera_info with the right
// frame_id and identical stamps taken from the server's X-Timestamp; then the server is killed and
// restarted on the same port and the node must be back within 2 s (the requirement).
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <thread>

using mcl::ingest::MjpegServer;
using mcl::ingest::MjpegServerOptions;

namespace {

std::vector<uint8_t> test_jpeg() {
  cv::Mat photo = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/baboon.jpg", cv::IMREAD_COLOR);
  cv::Mat frame;
  cv::resize(photo, frame, cv::Size(640, 360));
  return mcl::ingest::JpegEncoder().encode(frame, 30);
}

struct Publisher {
  Publisher(MjpegServer& server, const std::vector<uint8_t>& jpeg) {
    thread = std::thread([this, &server, jpeg] {
      while (!done) {
        const double stamp = ros::WallTime::now().toSec();
        server.publish(jpeg, stamp);
        {
          std::lock_guard<std::mutex> lock(mutex);
          stamps.push_back(stamp);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(33));
      }
    });
  }
  ~Publisher() {
    done = true;
    thread.join();
  }
  bool published(double stamp) {
    std::lock_guard<std::mutex> lock(mutex);
    for (double s : stamps)
      if (std::abs(s - stamp) < 1e-5) return true;
    return false;
  }
  std::atomic<bool> done{false};
  std::mutex mutex;
  std::vector<double> stamps;
  std::thread thread;
};

struct Received {
  std::mutex mutex;
  std::vector<sensor_msgs::CompressedImageConstPtr> compressed;
  std::vector<sensor_msgs::ImageConstPtr> images;
  std::vector<sensor_msgs::CameraInfoConstPtr> infos;
  size_t compressed_count() {
    std::lock_guard<std::mutex> lock(mutex);
    return compressed.size();
  }
};

bool spin_until(const std::function<bool()>& done, double timeout_s) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.005).sleep();
  }
  return done();
}

// The node executable, or (~nodelet:=true, mjpeg_camera_nodelet.test) the same class loaded as the
// nodelet multicam_localization/MjpegCamera by Debian's nodelet loader in standalone mode.
pid_t start_camera_node(const std::string& url, bool as_nodelet) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string url_arg = "_url:=" + url;
    if (as_nodelet) {
      const char* loader = "/usr/lib/nodelet/nodelet";
      execl(loader, loader, "standalone", "multicam_localization/MjpegCamera", "__name:=cam0_driver", "__ns:=/cam0",
            url_arg.c_str(), "_camera_name:=cam0", "_reconnect_max_s:=0.5", static_cast<char*>(nullptr));
    } else {
      const std::string exe = std::string(MCL_BIN_DIR) + "/mjpeg_camera";
      execl(exe.c_str(), exe.c_str(), "__name:=cam0_driver", "__ns:=/cam0", url_arg.c_str(), "_camera_name:=cam0",
            "_reconnect_max_s:=0.5", static_cast<char*>(nullptr));
    }
    _exit(127);
  }
  return pid;
}

}  // namespace

TEST(MjpegCameraNode, PublishesBothTopicsAndReconnectsAfterTheServerRestarts) {
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  Received rx;
  auto sub_c = nh.subscribe<sensor_msgs::CompressedImage>("/cam0/image_raw/compressed", 50,
                                                          [&](const sensor_msgs::CompressedImageConstPtr& m) {
                                                            std::lock_guard<std::mutex> lock(rx.mutex);
                                                            rx.compressed.push_back(m);
                                                          });
  auto sub_i = nh.subscribe<sensor_msgs::Image>("/cam0/image_raw", 50, [&](const sensor_msgs::ImageConstPtr& m) {
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.images.push_back(m);
  });
  auto sub_ci =
      nh.subscribe<sensor_msgs::CameraInfo>("/cam0/camera_info", 50, [&](const sensor_msgs::CameraInfoConstPtr& m) {
        std::lock_guard<std::mutex> lock(rx.mutex);
        rx.infos.push_back(m);
      });

  const std::vector<uint8_t> jpeg = test_jpeg();
  auto server = std::make_unique<MjpegServer>();
  const int port = server->port();
  const pid_t node = start_camera_node(server->stream_url(), ros::NodeHandle("~").param("nodelet", false));
  ASSERT_GT(node, 0);
  {
    Publisher publisher(*server, jpeg);
    ASSERT_TRUE(spin_until(
        [&] {
          std::lock_guard<std::mutex> lock(rx.mutex);
          return rx.compressed.size() >= 5 && rx.images.size() >= 5 && rx.infos.size() >= 5;
        },
        30.0))
        << "compressed " << rx.compressed.size() << " images " << rx.images.size() << " infos " << rx.infos.size();
    std::lock_guard<std::mutex> lock(rx.mutex);
    const auto& c = rx.compressed.back();
    EXPECT_EQ(c->header.frame_id, "cam0_optical");
    EXPECT_EQ(c->format, "jpeg");
    EXPECT_EQ(c->data, jpeg);  // the camera's bytes, unchanged
    EXPECT_TRUE(publisher.published(c->header.stamp.toSec())) << "stamp not the server's X-Timestamp";
    const auto& img = rx.images.back();
    EXPECT_EQ(img->header.frame_id, "cam0_optical");
    EXPECT_EQ(img->encoding, "bgr8");
    EXPECT_EQ(img->width, 640u);
    EXPECT_EQ(img->height, 360u);
    // Decoded pixels match an independent decode of the same bytes.
    const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_COLOR);
    const cv::Mat ours(360, 640, CV_8UC3, const_cast<uint8_t*>(img->data.data()), img->step);
    EXPECT_LT(cv::norm(ours, reference, cv::NORM_L1) / ours.total(), 1.5);
    // camera_info: same stamp and frame as an image.
    bool matched = false;
    for (const auto& info : rx.infos) {
      if (info->header.stamp == img->header.stamp) {
        matched = true;
        EXPECT_EQ(info->header.frame_id, "cam0_optical");
        EXPECT_EQ(info->width, 640u);
      }
    }
    EXPECT_TRUE(matched);
  }

  // Kill the server; the node must stay up and retry.
  server.reset();
  ros::WallDuration(1.5).sleep();
  EXPECT_EQ(waitpid(node, nullptr, WNOHANG), 0) << "mjpeg_camera exited when the camera went away";
  const size_t before = rx.compressed_count();

  MjpegServerOptions same_port;
  same_port.port = port;
  MjpegServer restarted(same_port);
  Publisher publisher(restarted, jpeg);
  const ros::WallTime back = ros::WallTime::now();
  ASSERT_TRUE(spin_until([&] { return rx.compressed_count() > before; }, 10.0));
  const double reconnect_s = (ros::WallTime::now() - back).toSec();
  std::printf("[ measured ] mjpeg_camera republished %.3f s after the server came back\n", reconnect_s);
  EXPECT_LT(reconnect_s, 2.0);

  kill(node, SIGINT);
  int status = 0;
  waitpid(node, &status, 0);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "mjpeg_camera_test");
  return RUN_ALL_TESTS();
}
