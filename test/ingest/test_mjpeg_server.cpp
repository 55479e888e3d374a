// MjpegServer over a real loopback socket, read with libcurl; the wire format is checked byte for
// byte against what mjpg-streamer/ustreamer clients expect.
#include "multicam_localization/ingest/mjpeg_server.hpp"

#include "fake_jpeg.hpp"

#include <curl/curl.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>

using mcl::ingest::MjpegServer;
using mcl::ingest::MjpegServerOptions;

namespace {

struct Fetch {
  CURLcode code = CURLE_OK;
  long status = 0;
  std::string headers;
  std::string body;
  size_t stop_after = 0;  // 0: read to the end
};

size_t on_body(char* data, size_t size, size_t count, void* user) {
  auto* fetch = static_cast<Fetch*>(user);
  fetch->body.append(data, size * count);
  if (fetch->stop_after && fetch->body.size() >= fetch->stop_after) return 0;  // abort the transfer
  return size * count;
}

size_t on_header(char* data, size_t size, size_t count, void* user) {
  static_cast<Fetch*>(user)->headers.append(data, size * count);
  return size * count;
}

Fetch fetch(const std::string& url, size_t stop_after = 0, long timeout_ms = 3000, const std::string& userpwd = "") {
  Fetch f;
  f.stop_after = stop_after;
  CURL* curl = curl_easy_init();
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &f);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &f);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeout_ms);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  if (!userpwd.empty()) curl_easy_setopt(curl, CURLOPT_USERPWD, userpwd.c_str());
  f.code = curl_easy_perform(curl);
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &f.status);
  curl_easy_cleanup(curl);
  return f;
}

using ingest_test::fake_jpeg;

std::string part(const std::vector<uint8_t>& jpeg, const std::string& stamp, bool with_length = true) {
  std::string p = "--mclframe\r\nContent-Type: image/jpeg\r\n";
  if (with_length) p += "Content-Length: " + std::to_string(jpeg.size()) + "\r\n";
  p += "X-Timestamp: " + stamp + "\r\n\r\n";
  p.append(jpeg.begin(), jpeg.end());
  return p + "\r\n";
}

// Publishes a frame every period until destroyed, so stream readers always get new parts.
struct Publisher {
  Publisher(MjpegServer& server, std::vector<uint8_t> jpeg, std::chrono::milliseconds period)
      : thread([&server, jpeg, period, this] {
          double stamp = 100.0;
          while (!done) {
            server.publish(jpeg, stamp += 0.25);
            std::this_thread::sleep_for(period);
          }
        }) {}
  ~Publisher() {
    done = true;
    thread.join();
  }
  std::atomic<bool> done{false};
  std::thread thread;
};

}  // namespace

TEST(MjpegServer, PicksAFreeLoopbackPort) {
  MjpegServer a, b;
  EXPECT_GT(a.port(), 0);
  EXPECT_GT(b.port(), 0);
  EXPECT_NE(a.port(), b.port());
  EXPECT_EQ(a.stream_url(), "http://127.0.0.1:" + std::to_string(a.port()) + "/?action=stream");
  EXPECT_TRUE(a.running());
}

TEST(MjpegServer, SnapshotServesTheLatestFrameWithItsTimestamp) {
  MjpegServer server;
  const Fetch before = fetch(server.snapshot_url());
  EXPECT_EQ(before.status, 503);
  const auto first = fake_jpeg(1000, 0x11);
  const auto second = fake_jpeg(2345, 0x22);
  server.publish(first, 12.5);
  server.publish(second, 1700000000.123456);
  const Fetch f = fetch(server.snapshot_url());
  ASSERT_EQ(f.code, CURLE_OK) << curl_easy_strerror(f.code);
  EXPECT_EQ(f.status, 200);
  EXPECT_EQ(f.body, std::string(second.begin(), second.end()));
  EXPECT_NE(f.headers.find("Content-Type: image/jpeg"), std::string::npos) << f.headers;
  EXPECT_NE(f.headers.find("X-Timestamp: 1700000000.123456"), std::string::npos) << f.headers;
}

TEST(MjpegServer, StreamSpeaksMultipartXMixedReplace) {
  MjpegServer server;
  const auto jpeg = fake_jpeg(5000, 0x5a);
  server.publish(jpeg, 42.0);  // a client connecting gets the current frame at once
  const std::string expected = part(jpeg, "42.000000");
  const Fetch f = fetch(server.stream_url(), expected.size());
  EXPECT_EQ(f.code, CURLE_WRITE_ERROR);  // we aborted after one part
  EXPECT_EQ(f.status, 200);
  EXPECT_NE(f.headers.find("Content-Type: multipart/x-mixed-replace;boundary=mclframe"), std::string::npos)
      << f.headers;
  ASSERT_GE(f.body.size(), expected.size());
  EXPECT_EQ(f.body.substr(0, expected.size()), expected);
  // "/" without an action is the stream as well (mjpg-streamer's and ustreamer's default page differs,
  // but cameras are usually configured with the bare URL).
  const std::string root = "http://127.0.0.1:" + std::to_string(server.port()) + "/";
  const Fetch g = fetch(root, expected.size());
  EXPECT_EQ(g.body.substr(0, expected.size()), expected);
}

// A camera that sends no timestamp: kNoTimestamp leaves the X-Timestamp header out of the part and
// of the snapshot (the rest of the part is unchanged).
TEST(MjpegServer, NonFiniteStampSendsNoTimestampHeader) {
  MjpegServer server;
  const auto jpeg = fake_jpeg(4000, 0x6b);
  server.publish(jpeg, mcl::ingest::kNoTimestamp);
  std::string expected =
      "--mclframe\r\nContent-Type: image/jpeg\r\nContent-Length: " + std::to_string(jpeg.size()) + "\r\n\r\n";
  expected.append(jpeg.begin(), jpeg.end());
  expected += "\r\n";
  const Fetch f = fetch(server.stream_url(), expected.size());
  ASSERT_GE(f.body.size(), expected.size());
  EXPECT_EQ(f.body.substr(0, expected.size()), expected);
  const Fetch snap = fetch(server.snapshot_url());
  EXPECT_EQ(snap.status, 200);
  EXPECT_EQ(snap.body, std::string(jpeg.begin(), jpeg.end()));
  EXPECT_EQ(snap.headers.find("X-Timestamp"), std::string::npos) << snap.headers;
  // The next frame with a stamp carries it again.
  server.publish(jpeg, 7.25);
  EXPECT_NE(fetch(server.snapshot_url()).headers.find("X-Timestamp: 7.250000"), std::string::npos);
}

TEST(MjpegServer, ConsecutivePartsCarryEachPublishedFrame) {
  MjpegServerOptions options;
  options.send_content_length = false;
  MjpegServer server(options);
  const auto a = fake_jpeg(300, 0xA1);
  server.publish(a, 1.0);
  std::string collected;
  std::thread reader([&] { collected = fetch(server.stream_url(), 2 * part(a, "1.000000", false).size()).body; });
  // Publish the second frame once the first has gone out.
  for (int i = 0; i < 200 && server.stats().parts_sent == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto b = fake_jpeg(300, 0xB2);
  server.publish(b, 2.0);
  reader.join();
  EXPECT_EQ(collected, part(a, "1.000000", false) + part(b, "2.000000", false));
  EXPECT_EQ(collected.find("Content-Length"), std::string::npos);
}

TEST(MjpegServer, ServesSeveralClientsAtOnce) {
  MjpegServer server;
  const auto jpeg = fake_jpeg(20000, 0x33);
  Publisher publisher(server, jpeg, std::chrono::milliseconds(10));
  const size_t want = 5 * (jpeg.size() + 100);
  std::vector<Fetch> results(4);
  std::vector<std::thread> readers;
  for (auto& r : results) readers.emplace_back([&] { r = fetch(server.stream_url(), want); });
  for (auto& t : readers) t.join();
  for (const auto& r : results) {
    EXPECT_EQ(r.status, 200);
    EXPECT_GE(r.body.size(), want);
    EXPECT_EQ(r.body.rfind("--mclframe\r\n", 0), 0u);
  }
}

TEST(MjpegServer, UnknownPathsAndActionsAre404) {
  MjpegServer server;
  const std::string base = "http://127.0.0.1:" + std::to_string(server.port());
  EXPECT_EQ(fetch(base + "/?action=nope").status, 404);
  const Fetch f = fetch(base + "/video.mjpg");
  EXPECT_EQ(f.status, 404);
  EXPECT_NE(f.body.find("action=stream"), std::string::npos) << f.body;
}

TEST(MjpegServer, BasicAuthGuardsTheStream) {
  MjpegServerOptions options;
  options.username = "lab";
  options.password = "s3cret:with:colons";
  MjpegServer server(options);
  server.publish(fake_jpeg(100, 1), 1.0);
  const Fetch none = fetch(server.snapshot_url());
  EXPECT_EQ(none.status, 401);
  EXPECT_NE(none.headers.find("WWW-Authenticate: Basic"), std::string::npos);
  EXPECT_EQ(fetch(server.snapshot_url(), 0, 3000, "lab:wrong").status, 401);
  EXPECT_EQ(fetch(server.snapshot_url(), 0, 3000, "lab:s3cret:with:colons").status, 200);
}

TEST(MjpegServer, StopEndsStreamsAndFreesThePort) {
  auto server = std::make_unique<MjpegServer>();
  const int port = server->port();
  const auto jpeg = fake_jpeg(1000, 7);
  server->publish(jpeg, 1.0);
  Fetch result;
  std::thread reader([&] { result = fetch(server->stream_url(), 0, 10000); });
  for (int i = 0; i < 200 && server->stats().parts_sent == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto t0 = std::chrono::steady_clock::now();
  server->stop();
  reader.join();
  // The reader's transfer ended because the server closed it, not because of its 10 s timeout.
  EXPECT_NE(result.code, CURLE_OPERATION_TIMEDOUT);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_FALSE(server->running());
  server->stop();  // idempotent
  server.reset();

  MjpegServerOptions same;
  same.port = port;
  MjpegServer restarted(same);
  EXPECT_EQ(restarted.port(), port);
  restarted.publish(jpeg, 2.0);
  EXPECT_EQ(fetch(restarted.snapshot_url()).status, 200);
}

TEST(MjpegServer, BindingABusyPortThrows) {
  MjpegServer first;
  MjpegServerOptions same;
  same.port = first.port();
  same.bind_address = "127.0.0.1";
  try {
    MjpegServer second(same);
    FAIL() << "two servers bound port " << same.port;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("port in use"), std::string::npos) << e.what();
  }
  MjpegServerOptions bad;
  bad.bind_address = "203.0.113.7";  // TEST-NET-3: not an address of this machine
  EXPECT_THROW(MjpegServer{bad}, std::runtime_error);
}
