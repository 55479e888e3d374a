// The stream client against hostile HTTP servers on loopback (HostileServer: real sockets, bytes
// written by the test): garbage, a lying Content-Length, a frame cut short, no boundary, a drip,
// early closes, 401/500/redirect loops and a 2 GB part claim. For each: the client stays alive
// (stop() returns), gives up a connection that cannot make progress and reconnects, delivers every
// good frame and only good frames, and counts the cause.
#include "multicam_localization/ingest/stream_client.hpp"

#include "fake_jpeg.hpp"
#include "fast_client_options.hpp"
#include "hostile_server.hpp"

#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>

using namespace mcl::ingest;
using namespace std::chrono_literals;
using namespace ingest_test;

namespace {

struct Sink {
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<std::vector<uint8_t>> frames;
  std::vector<std::string> errors;

  MjpegStreamClient::FrameCallback frame_callback() {
    return [this](MjpegFrame&& f, const FrameTiming&) {
      std::lock_guard<std::mutex> lock(mutex);
      frames.push_back(std::move(f.data));
      changed.notify_all();
    };
  }
  MjpegStreamClient::StatusCallback status_callback() {
    return [this](const std::string& message, bool is_error) {
      std::lock_guard<std::mutex> lock(mutex);
      if (is_error) errors.push_back(message);
      changed.notify_all();
    };
  }
  // Polls `done` (with the lock held) until true or the timeout: some conditions (the client's
  // counters) change without a callback.
  bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds timeout = 10000ms) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::unique_lock<std::mutex> lock(mutex);
    while (!done()) {
      if (std::chrono::steady_clock::now() > end) return false;
      changed.wait_for(lock, 20ms);
    }
    return true;
  }
  bool has_error(const std::string& needle) {  // call with the lock held
    for (const auto& e : errors)
      if (e.find(needle) != std::string::npos) return true;
    return false;
  }
  std::string all_errors() {
    std::lock_guard<std::mutex> lock(mutex);
    std::string all;
    for (const auto& e : errors) all += e + "\n";
    return all;
  }
};

// Distinct good frames: frame k is fake_jpeg(1000 + k, k).
std::vector<uint8_t> good(int k) { return fake_jpeg(1000 + static_cast<size_t>(k), static_cast<uint8_t>(k)); }

// stop() must come back promptly whatever the server is doing: the client is alive, not wedged.
void expect_stops(MjpegStreamClient& client) {
  const auto start = std::chrono::steady_clock::now();
  client.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - start, 2s) << "stop() hung";
}

}  // namespace

TEST(FaultInjection, GarbageAfterAValidHeaderIsAbandonedWithAClearError) {
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    const std::string junk(16 * 1024, 'z');
    while (!server.stopping() && send_all(fd, junk)) sleep_ms(5);
  });
  Sink sink;
  auto o = fast_client_options(server.url());
  o.stall_timeout_s = 0.5;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.has_error("no frame boundary in") && server.connections() >= 2; }))
      << sink.all_errors();
  expect_stops(client);
  const auto s = client.stats();
  EXPECT_EQ(s.frames, 0u);
  EXPECT_GE(s.no_frame_timeouts, 1u);
  EXPECT_GE(s.reconnects, 1u);
  EXPECT_GT(s.parser.garbage_bytes, 0u);
  EXPECT_EQ(s.parser.delimiters, 0u);
}

TEST(FaultInjection, ABoundaryThatNeverComesIsAbandoned) {
  // The declared boundary is "frame"; the parts use another one, so no delimiter ever matches.
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header("frame"))) return;
    for (int k = 0; !server.stopping() && send_all(fd, mjpeg_part(good(k), std::nullopt, true, "other")); ++k)
      sleep_ms(5);
  });
  Sink sink;
  auto o = fast_client_options(server.url());
  o.stall_timeout_s = 0.5;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.has_error("no frame boundary in") && server.connections() >= 2; }))
      << sink.all_errors();
  expect_stops(client);
  EXPECT_EQ(client.stats().frames, 0u);
  EXPECT_GE(client.stats().no_frame_timeouts, 1u);
}

TEST(FaultInjection, ALyingContentLengthDropsOnlyThatFrame) {
  // Every third part announces more bytes than it sends (a frame cut short): the others arrive
  // intact, the short ones never.
  constexpr int kParts = 30;
  HostileServer server([&](int fd, int connection) {
    read_request(fd);
    if (connection > 0 || !send_all(fd, multipart_response_header())) return;
    for (int k = 0; k < kParts; ++k) {
      std::vector<uint8_t> body = good(k);
      std::optional<uint64_t> announced;
      if (k % 3 == 1) {
        announced = body.size();
        body.resize(body.size() / 2);  // SOI, half the data, no EOI
      }
      if (!send_all(fd, mjpeg_part(body, announced))) return;
      sleep_ms(2);
    }
    while (!server.stopping()) sleep_ms(10);  // hold the connection open
  });
  Sink sink;
  MjpegStreamClient client(fast_client_options(server.url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 20; })) << sink.all_errors();
  // Wait for the last part's successor to be counted (the last short part is k = 28).
  ASSERT_TRUE(sink.wait_for([&] { return client.stats().parser.content_length_mismatches >= 10; }));
  expect_stops(client);
  ASSERT_EQ(sink.frames.size(), 20u);
  size_t i = 0;
  for (int k = 0; k < kParts; ++k) {
    if (k % 3 == 1) continue;
    EXPECT_EQ(sink.frames[i++], good(k)) << "part " << k;
  }
  EXPECT_EQ(client.stats().parser.content_length_mismatches, 10u);
  EXPECT_EQ(client.stats().parser.dropped_parts(), 10u);
}

TEST(FaultInjection, AFrameWithoutContentLengthCutShortIsDropped) {
  HostileServer server([&](int fd, int connection) {
    read_request(fd);
    if (connection > 0 || !send_all(fd, multipart_response_header())) return;
    std::vector<uint8_t> cut = good(1);
    cut.resize(cut.size() - 300);
    send_all(fd, mjpeg_part(good(0), std::nullopt, false) + mjpeg_part(cut, std::nullopt, false) +
                     mjpeg_part(good(2), std::nullopt, false) + "--frame\r\n");
    while (!server.stopping()) sleep_ms(10);
  });
  Sink sink;
  MjpegStreamClient client(fast_client_options(server.url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 2; })) << sink.all_errors();
  expect_stops(client);
  ASSERT_EQ(sink.frames.size(), 2u);
  EXPECT_EQ(sink.frames[0], good(0));
  EXPECT_EQ(sink.frames[1], good(2));
  EXPECT_EQ(client.stats().parser.missing_eoi_parts, 1u);
}

TEST(FaultInjection, ADripThatNeverCompletesAFrameIsAbandoned) {
  // One byte every 5 ms: bytes keep flowing (never a stall) but a 1 kB frame would take 5 s.
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    const std::string p = mjpeg_part(good(0));
    for (char c : p) {
      if (server.stopping() || !send_all(fd, std::string(1, c))) return;
      sleep_ms(5);
    }
  });
  Sink sink;
  auto o = fast_client_options(server.url());
  o.stall_timeout_s = 0.5;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.has_error("no complete frame in") && server.connections() >= 2; }))
      << sink.all_errors();
  expect_stops(client);
  EXPECT_EQ(client.stats().frames, 0u);
  EXPECT_GE(client.stats().no_frame_timeouts, 1u);
  EXPECT_EQ(client.stats().stalls, 0u) << "bytes flowed: a watchdog timeout, not a stall";
}

TEST(FaultInjection, ADripThatCompletesFramesInTimeIsKept) {
  // The same drip, but a frame a few hundred bytes long that completes well within stall_timeout_s.
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    for (int k = 0; !server.stopping(); ++k) {
      const std::string p = mjpeg_part(fake_jpeg(64, static_cast<uint8_t>(k)));
      for (size_t i = 0; i < p.size(); i += 8) {
        if (server.stopping() || !send_all(fd, p.substr(i, 8))) return;
        sleep_ms(2);
      }
    }
  });
  Sink sink;
  auto o = fast_client_options(server.url());
  o.stall_timeout_s = 1.0;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 5; })) << sink.all_errors();
  expect_stops(client);
  EXPECT_EQ(client.stats().no_frame_timeouts, 0u) << sink.all_errors();
  EXPECT_EQ(client.stats().connects, 1u);
}

TEST(FaultInjection, CloseAfterEveryThreeFramesKeepsFramesComing) {
  HostileServer server([&](int fd, int connection) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    for (int k = 0; k < 3; ++k) {
      if (!send_all(fd, mjpeg_part(good(connection * 3 + k)))) return;
      sleep_ms(10);
    }
  });
  Sink sink;
  MjpegStreamClient client(fast_client_options(server.url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 12; })) << sink.all_errors();
  expect_stops(client);
  const auto s = client.stats();
  EXPECT_GE(s.connects, 4u);
  EXPECT_GE(s.reconnects, 3u);
  EXPECT_EQ(s.parser.dropped_parts(), 0u);
  // Every frame delivered was one the server sent, whole.
  std::lock_guard<std::mutex> lock(sink.mutex);
  for (size_t i = 0; i < sink.frames.size(); ++i) EXPECT_EQ(sink.frames[i], good(static_cast<int>(i))) << i;
}

TEST(FaultInjection, HttpErrorsAndRedirectLoopsAreRetriedAndReported) {
  struct Case {
    std::string response;
    std::string expected_error;
  };
  const std::vector<Case> cases = {
      {"HTTP/1.1 401 Unauthorized\r\nWWW-Authenticate: Basic realm=\"cam\"\r\nContent-Length: 0\r\n\r\n", "HTTP 401"},
      {"HTTP/1.1 500 Internal Server Error\r\nContent-Length: 4\r\n\r\noops", "HTTP 500"},
      {"HTTP/1.1 302 Found\r\nLocation: /stream\r\nContent-Length: 0\r\n\r\n", "redirect"},
  };
  for (const Case& c : cases) {
    HostileServer server([&](int fd, int) {
      read_request(fd);
      send_all(fd, c.response);
      // curl may reuse the connection for the redirect: answer every request on it the same way.
      while (!server.stopping()) {
        read_request(fd);
        if (!send_all(fd, c.response)) return;
      }
    });
    Sink sink;
    auto o = fast_client_options(server.url());
    o.username = "user";
    o.password = "s3cret-pw";
    MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
    client.start();
    ASSERT_TRUE(sink.wait_for([&] { return sink.errors.size() >= 3; })) << c.expected_error;
    expect_stops(client);
    const std::string errors = sink.all_errors();
    EXPECT_NE(errors.find(c.expected_error), std::string::npos) << errors;
    EXPECT_EQ(errors.find("s3cret-pw"), std::string::npos) << "password printed";
    EXPECT_GE(client.stats().failed_attempts, 3u);
    EXPECT_EQ(client.stats().frames, 0u);
  }
}

TEST(FaultInjection, ARedirectToAGoodStreamIsFollowed) {
  HostileServer server([&](int fd, int) {
    read_request(fd);
    send_all(fd, "HTTP/1.1 302 Found\r\nLocation: /real\r\nContent-Length: 0\r\n\r\n");
    read_request(fd);  // curl reuses the connection for /real
    if (!send_all(fd, multipart_response_header())) return;
    for (int k = 0; !server.stopping() && send_all(fd, mjpeg_part(good(k))); ++k) sleep_ms(10);
  });
  Sink sink;
  MjpegStreamClient client(fast_client_options(server.url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 3; })) << sink.all_errors();
  expect_stops(client);
  EXPECT_EQ(sink.frames[0], good(0));
}

TEST(FaultInjection, ATwoGigabytePartClaimIsSkippedAndTheNextFrameDelivered) {
  HostileServer server([&](int fd, int connection) {
    read_request(fd);
    if (connection > 0 || !send_all(fd, multipart_response_header())) return;
    // 2 GB announced, 1 MB sent, then the next part.
    std::string head = "--frame\r\nContent-Type: image/jpeg\r\nContent-Length: 2147483648\r\n\r\n\xFF\xD8";
    if (!send_all(fd, head)) return;
    const std::string filler(64 * 1024, 'q');
    for (int i = 0; i < 16; ++i)
      if (!send_all(fd, filler)) return;
    send_all(fd, "\r\n" + mjpeg_part(good(1)) + mjpeg_part(good(2)));
    while (!server.stopping()) sleep_ms(10);
  });
  Sink sink;
  MjpegStreamClient client(fast_client_options(server.url()), sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 2; })) << sink.all_errors();
  expect_stops(client);
  EXPECT_EQ(sink.frames[0], good(1));
  EXPECT_EQ(client.stats().parser.oversize_parts, 1u);
}

TEST(FaultInjection, AnEndlessPartIsCutAtTheByteBound) {
  // A 2 GB claim the server means: bytes without end, never a frame. The byte bound gives the
  // connection up long before 2 GB (here 4 x a 64 kB max_frame_bytes).
  std::atomic<uint64_t> sent{0};
  HostileServer server([&](int fd, int) {
    read_request(fd);
    if (!send_all(fd, multipart_response_header())) return;
    if (!send_all(fd, "--frame\r\nContent-Type: image/jpeg\r\nContent-Length: 2147483648\r\n\r\n\xFF\xD8")) return;
    const std::string filler(64 * 1024, 'q');
    while (!server.stopping() && send_all(fd, filler)) sent += filler.size();
  });
  Sink sink;
  auto o = fast_client_options(server.url());
  o.stall_timeout_s = 30;  // only the byte bound can end it within the test's wait
  o.parser.max_frame_bytes = 64 * 1024;
  MjpegStreamClient client(o, sink.frame_callback(), sink.status_callback());
  client.start();
  ASSERT_TRUE(sink.wait_for([&] { return sink.has_error("no complete frame in") && server.connections() >= 2; }))
      << sink.all_errors();
  expect_stops(client);
  EXPECT_GE(client.stats().no_frame_timeouts, 1u);
  EXPECT_GE(client.stats().parser.oversize_parts, 1u);
  std::printf("[ measured ] the server had sent %.1f MB over all connections when the client gave up twice\n",
              sent / 1e6);
}
