// MjpegStreamClient against a real MjpegServer over loopback: streaming, snapshot polling,
// server kill/restart, auth failures, 404 and stalls.
#include "multicam_localization/ingest/mjpeg_server.hpp"
#include "multicam_localization/ingest/stream_client.hpp"

#include "fake_jpeg.hpp"
#include "fast_client_options.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

using namespace mcl::ingest;
using namespace std::chrono_literals;

namespace {

using ingest_test::fake_jpeg;

// Collects what the client delivers and says.
struct Sink {
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<MjpegFrame> frames;
  std::vector<std::string> errors, infos;

  MjpegStreamClient::FrameCallback frame_callback() {
    return [this](MjpegFrame&& f, const FrameTiming&) {
      std::lock_guard<std::mutex> lock(mutex);
      frames.push_back(std::move(f));
      changed.notify_all();
    };
  }
  MjpegStreamClient::StatusCallback status_callback() {
    return [this](const std::string& message, bool is_error) {
      std::lock_guard<std::mutex> lock(mutex);
      (is_error ? errors : infos).push_back(message);
      changed.notify_all();
    };
  }
  bool wait_frames(size_t n, std::chrono::milliseconds timeout = 5000ms) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, timeout, [&] { return frames.size() >= n; });
  }
  bool wait_error(const std::string& needle, std::chrono::milliseconds timeout = 5000ms) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, timeout, [&] {
      for (const auto& e : errors)
        if (e.find(needle) != std::string::npos) return true;
      return false;
    });
  }
  size_t frame_count() {
    std::lock_guard<std::mutex> lock(mutex);
    return frames.size();
  }
  std::string all_messages() {
    std::lock_guard<std::mutex> lock(mutex);
    std::string all;
    for (const auto& m : errors) all += m + "\n";
    for (const auto& m : infos) all += m + "\n";
    return all;
  }
};

struct Publisher {
  Publisher(MjpegServer& server, std::chrono::milliseconds period) : server(server) {
    // The first frame before the constructor returns: a client started next never finds the server
    // without a frame (a snapshot poll would get 503 if the thread had not published yet).
    publish(0);
    thread = std::thread([this, period] {
      for (uint8_t n = 1;; ++n) {
        std::this_thread::sleep_for(period);
        if (done) return;
        publish(n);
      }
    });
  }
  void publish(uint8_t n) { server.publish(fake_jpeg(4000 + n, n), 1000.0 + n * 0.01); }
  ~Publisher() {
    done = true;
    thread.join();
  }
  MjpegServer& server;
  std::atomic<bool> done{false};
  std::thread thread;
};

StreamClientOptions fast_options(const std::string& url) { return fast_client_options(url); }

}  // namespace

TEST(MjpegStreamClient, RedactsCredentials) {
  EXPECT_EQ(MjpegStreamClient::redact_url("http://lab:s3cret@10.0.0.5:8080/?action=stream"),
            "http://***@10.0.0.5:8080/?action=stream");
  EXPECT_EQ(MjpegStreamClient::redact_url("http://10.0.0.5/a@b"), "http://10.0.0.5/a@b");
  EXPECT_EQ(MjpegStreamClient::redact_url("http://u:p@h"), "http://***@h");
}

TEST(MjpegStreamClient, RejectsUnusableOptions) {
  EXPECT_THROW(MjpegStreamClient(fast_options("rtsp://cam/stream"), {}), std::invalid_argument);
  auto bad = fast_options("http://127.0.0.1:1/");
  bad.stall_timeout_s = 0;
  EXPECT_THROW(MjpegStreamClient(bad, {}), std::invalid_argument);
}

TEST(MjpegStreamClient, ReceivesTheServersFramesWithTimestamps) {
  MjpegServer server;
  server.publish(fake_jpeg(5000, 0x42), 1234.5);
  Sink sink;
  MjpegStreamClient client(fast_options(server.stream_url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_frames(1)) << sink.all_messages();
  {
    std::lock_guard<std::mutex> lock(sink.mutex);
    EXPECT_EQ(sink.frames[0].data, fake_jpeg(5000, 0x42));
    ASSERT_TRUE(sink.frames[0].timestamp_s);
    EXPECT_DOUBLE_EQ(*sink.frames[0].timestamp_s, 1234.5);
  }
  {
    Publisher publisher(server, 5ms);
    ASSERT_TRUE(sink.wait_frames(20)) << sink.all_messages();
  }
  const auto stats = client.stats();
  EXPECT_EQ(stats.connects, 1u);
  EXPECT_EQ(stats.reconnects, 0u);
  EXPECT_TRUE(stats.connected);
  EXPECT_EQ(stats.last_http_status, 200);
  EXPECT_EQ(stats.parser.malformed_parts, 0u);
  EXPECT_GE(stats.frames, 20u);
  client.stop();
}

TEST(MjpegStreamClient, ReconnectsAfterTheServerIsKilledAndRestarted) {
  auto server = std::make_unique<MjpegServer>();
  const int port = server->port();
  const std::string url = server->stream_url();
  Sink sink;
  MjpegStreamClient client(fast_options(url), sink.frame_callback(), sink.status_callback());
  client.start();
  {
    Publisher publisher(*server, 10ms);
    ASSERT_TRUE(sink.wait_frames(3)) << sink.all_messages();
  }
  server.reset();  // kill: connection dropped, port closed
  ASSERT_TRUE(sink.wait_error("127.0.0.1")) << sink.all_messages();
  std::this_thread::sleep_for(500ms);  // several refused attempts, backoff grows to its cap
  const size_t before = sink.frame_count();
  const auto failed = client.stats().failed_attempts;
  EXPECT_GE(failed, 2u);

  MjpegServerOptions same_port;
  same_port.port = port;
  MjpegServer restarted(same_port);
  Publisher publisher(restarted, 10ms);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(sink.wait_frames(before + 1)) << sink.all_messages();
  const double reconnect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ measured ] first frame %.3f s after the server came back (reconnect_max_s 0.2)\n", reconnect_s);
  const auto stats = client.stats();
  EXPECT_GE(stats.reconnects, 2u);
  EXPECT_EQ(stats.connects, 2u);
}

TEST(MjpegStreamClient, ReportsAuthFailuresAndNeverPrintsThePassword) {
  MjpegServerOptions options;
  options.username = "lab";
  options.password = "hunter2-secret";
  MjpegServer server(options);
  Publisher publisher(server, 10ms);
  {
    Sink sink;
    MjpegStreamClient client(fast_options(server.stream_url()), sink.frame_callback(), sink.status_callback());
    client.start();
    ASSERT_TRUE(sink.wait_error("HTTP 401")) << sink.all_messages();
    EXPECT_TRUE(sink.wait_error("credentials"));
    client.stop();
    EXPECT_EQ(sink.frame_count(), 0u);
    EXPECT_EQ(client.stats().last_http_status, 401);
  }
  {
    // Wrong password in the URL: 401, and the password appears in no message.
    Sink sink;
    const std::string url = "http://lab:wrong-pass-xyz@127.0.0.1:" + std::to_string(server.port()) + "/?action=stream";
    MjpegStreamClient client(fast_options(url), sink.frame_callback(), sink.status_callback());
    client.start();
    ASSERT_TRUE(sink.wait_error("HTTP 401")) << sink.all_messages();
    client.stop();
    EXPECT_EQ(sink.all_messages().find("wrong-pass-xyz"), std::string::npos) << sink.all_messages();
  }
  {
    Sink sink;  // credentials in the URL
    const std::string url = "http://lab:hunter2-secret@127.0.0.1:" + std::to_string(server.port()) + "/?action=stream";
    MjpegStreamClient client(fast_options(url), sink.frame_callback(), sink.status_callback());
    client.start();
    ASSERT_TRUE(sink.wait_frames(3)) << sink.all_messages();
    client.stop();
    EXPECT_EQ(sink.all_messages().find("hunter2"), std::string::npos) << sink.all_messages();
  }
  {
    Sink sink;  // credentials as options
    auto o = fast_options(server.stream_url());
    o.username = "lab";
    o.password = "hunter2-secret";
    MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
    client.start();
    ASSERT_TRUE(sink.wait_frames(3)) << sink.all_messages();
  }
}

TEST(MjpegStreamClient, ReportsNotFoundAndKeepsRetrying) {
  MjpegServer server;
  Sink sink;
  MjpegStreamClient client(fast_options("http://127.0.0.1:" + std::to_string(server.port()) + "/video.cgi"),
                           sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_error("HTTP 404")) << sink.all_messages();
  std::this_thread::sleep_for(300ms);
  client.stop();
  EXPECT_GE(client.stats().reconnects, 1u);
  EXPECT_EQ(client.stats().last_http_status, 404);
}

TEST(MjpegStreamClient, DetectsAStalledStreamAndReconnects) {
  MjpegServer server;
  server.publish(fake_jpeg(3000, 9), 1.0);  // one frame, then silence with the connection open
  Sink sink;
  auto o = fast_options(server.stream_url());
  o.stall_timeout_s = 0.3;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_frames(1)) << sink.all_messages();
  ASSERT_TRUE(sink.wait_error("stalled")) << sink.all_messages();
  // After the reconnect the server's current frame is sent again.
  ASSERT_TRUE(sink.wait_frames(2)) << sink.all_messages();
  client.stop();
  EXPECT_GE(client.stats().stalls, 1u);
  EXPECT_GE(client.stats().connects, 2u);
}

TEST(MjpegStreamClient, PollsASnapshotUrl) {
  MjpegServer server;
  Publisher publisher(server, 5ms);
  Sink sink;
  auto o = fast_options(server.snapshot_url());
  o.snapshot_rate_hz = 50;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_frames(5)) << sink.all_messages();
  client.stop();
  std::lock_guard<std::mutex> lock(sink.mutex);
  EXPECT_TRUE(sink.frames[0].timestamp_s.has_value());
  EXPECT_EQ(sink.frames[0].content_type, "image/jpeg");
  EXPECT_EQ(client.stats().reconnects, 0u);  // polls are not reconnects
  EXPECT_TRUE(sink.errors.empty()) << sink.errors.front();
}

TEST(MjpegStreamClient, StopIsPromptWhileConnectedOrBackingOff) {
  MjpegServer server;
  server.publish(fake_jpeg(1000, 1), 1.0);
  Sink sink;
  auto o = fast_options(server.stream_url());
  o.stall_timeout_s = 30;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_frames(1));
  client.stop();  // would hang for the 30 s stall timeout if stop() could not interrupt curl
  EXPECT_FALSE(client.stats().connected);
  client.stop();
}
