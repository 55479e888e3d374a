// `mcloc ingest` (the built executable) against an MjpegServer serving real JPEGs over loopback.
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"

#include "../common/run_mcloc.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <cstdio>
#include <thread>

TEST(MclocIngest, ReportsFramesAndDecodedSize) {
  const cv::Mat photo = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/fruits.jpg", cv::IMREAD_COLOR);
  const auto jpeg = mcl::ingest::JpegEncoder().encode(photo, 50);
  mcl::ingest::MjpegServer server;
  std::atomic<bool> done{false};
  std::thread publisher([&] {
    while (!done) {
      server.publish(jpeg, std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const auto [status, out] =
      run_mcloc("ingest --url '" + server.stream_url() + "' --frames 20 --decode --scale 2 --json");
  done = true;
  publisher.join();
  ASSERT_EQ(status, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["frames"], 20);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["width"], 256);
  EXPECT_EQ(j["height"], 240);
  EXPECT_EQ(j["malformed_parts"], 0);
  EXPECT_EQ(j["decode_failures"], 0);
  EXPECT_NEAR(j["mean_frame_bytes"].get<double>(), static_cast<double>(jpeg.size()), 1.0);
  EXPECT_GT(j["fps"].get<double>(), 0.0);
  EXPECT_TRUE(j.contains("server_to_receipt_ms_p95"));
}

TEST(MclocIngest, UnreachableCameraTimesOutWithTheReason) {
  int port = 0;
  {
    mcl::ingest::MjpegServer probe;  // a port that was free a moment ago and is closed now
    port = probe.port();
  }
  const auto [status, out] =
      run_mcloc("ingest --url http://127.0.0.1:" + std::to_string(port) + "/ --frames 5 --timeout-s 1 --json");
  EXPECT_NE(status, 0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["frames"], 0);
  EXPECT_EQ(j["complete"], false);
  ASSERT_FALSE(j["errors"].empty());
  EXPECT_NE(j["errors"][0].get<std::string>().find("127.0.0.1"), std::string::npos);
}

// A camera on a lossy link: every 10th frame has a damaged header (its APP0 length). Each
// damaged frame is one decode failure; the good frames after it still decode (a decoder that kept
// libjpeg's failed state failed every frame after the first damaged one).
TEST(MclocIngest, DamagedFramesDoNotStopLaterFramesDecoding) {
  const cv::Mat photo = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/fruits.jpg", cv::IMREAD_COLOR);
  const auto jpeg = mcl::ingest::JpegEncoder().encode(photo, 50);
  auto damaged = jpeg;
  ASSERT_EQ(damaged[3], 0xE0);  // TurboJPEG writes a JFIF APP0 segment first
  damaged[4] = 0x01;            // its length: 16 -> 272, into the tables ("SOS before SOF")
  mcl::ingest::MjpegServer server;
  std::atomic<bool> done{false};
  std::thread publisher([&] {
    for (int n = 0; !done; ++n) {
      server.publish(n % 10 == 9 ? damaged : jpeg,
                     std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const auto [status, out] = run_mcloc("ingest --url '" + server.stream_url() + "' --frames 150 --decode --json");
  done = true;
  publisher.join();
  ASSERT_EQ(status, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["frames"], 150);
  const int failures = j["decode_failures"].get<int>();
  EXPECT_GE(failures, 1) << "no damaged frame reached the client: the test proves nothing";
  EXPECT_LE(failures, 30) << "good frames failed after a damaged one";
}
