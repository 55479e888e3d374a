// MjpegStreamClient against a camera that wants HTTP digest auth (RFC 7616, MD5, qop=auth, as
// many IP cameras do): a loopback server of this test checks the client's response hash
// independently; right credentials stream, wrong ones give a clear 401 and never leak the password.
#include "multicam_localization/ingest/stream_client.hpp"

#include <httplib.h>
#include <openssl/evp.h>

#include "fast_client_options.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <thread>

using namespace mcl::ingest;
using namespace std::chrono_literals;

namespace {

std::string md5_hex(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(text.data(), text.size(), digest, &n, EVP_md5(), nullptr);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

// key="value" or key=value pairs of an Authorization: Digest header.
std::map<std::string, std::string> digest_fields(const std::string& header) {
  std::map<std::string, std::string> fields;
  size_t i = header.find(' ');
  while (i != std::string::npos && i < header.size()) {
    while (i < header.size() && (header[i] == ' ' || header[i] == ',')) ++i;
    const size_t eq = header.find('=', i);
    if (eq == std::string::npos) break;
    const std::string key = header.substr(i, eq - i);
    std::string value;
    size_t j = eq + 1;
    if (j < header.size() && header[j] == '"') {
      const size_t close = header.find('"', j + 1);
      value = header.substr(j + 1, close - j - 1);
      j = close + 1;
    } else {
      const size_t comma = header.find(',', j);
      value = header.substr(j, comma == std::string::npos ? std::string::npos : comma - j);
      j = comma;
    }
    fields[key] = value;
    i = j;
  }
  return fields;
}

class DigestCamera {
 public:
  DigestCamera() {
    server_.Get("/", [this](const httplib::Request& req, httplib::Response& res) {
      if (!verify(req)) {
        ++challenges_;
        res.status = 401;
        res.set_header("WWW-Authenticate", "Digest realm=\"" + std::string(kRealm) + "\", qop=\"auth\", nonce=\"" +
                                               kNonce + "\", algorithm=MD5");
        return;
      }
      ++streams_;
      std::string body;
      for (int f = 0; f < 5; ++f) {  // five frames, then the connection ends (the client reconnects)
        std::string jpeg(3000, static_cast<char>(f));
        jpeg[0] = '\xFF', jpeg[1] = '\xD8', jpeg[jpeg.size() - 2] = '\xFF', jpeg[jpeg.size() - 1] = '\xD9';
        body += "--frame\r\nContent-Type: image/jpeg\r\nContent-Length: " + std::to_string(jpeg.size()) + "\r\n\r\n" +
                jpeg + "\r\n";
      }
      res.set_content(body, "multipart/x-mixed-replace; boundary=frame");
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    // bind_to_any_port already listens: connections wait in the backlog until the thread accepts.
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~DigestCamera() {
    server_.stop();
    thread_.join();
  }
  std::string url(const std::string& credentials = "") const {
    return "http://" + credentials + "127.0.0.1:" + std::to_string(port_) + "/?action=stream";
  }
  int streams() const { return streams_; }
  int challenges() const { return challenges_; }

 private:
  static constexpr const char* kRealm = "IP Camera";
  static constexpr const char* kNonce = "5f3c1a9e2b7d4c60";
  static constexpr const char* kUser = "admin";
  static constexpr const char* kPassword = "digest-pass-42";

  bool verify(const httplib::Request& req) const {
    const std::string header = req.get_header_value("Authorization");
    if (header.rfind("Digest ", 0) != 0) return false;
    auto f = digest_fields(header);
    if (f["username"] != kUser || f["realm"] != kRealm || f["nonce"] != kNonce || f["qop"] != "auth") return false;
    const std::string ha1 = md5_hex(std::string(kUser) + ":" + kRealm + ":" + kPassword);
    const std::string ha2 = md5_hex("GET:" + f["uri"]);
    return f["response"] == md5_hex(ha1 + ":" + kNonce + ":" + f["nc"] + ":" + f["cnonce"] + ":auth:" + ha2);
  }

  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<int> streams_{0}, challenges_{0};
};

struct Collected {
  std::mutex mutex;
  size_t frames = 0;
  std::string messages;
};

StreamClientOptions options_for(const std::string& url) { return fast_client_options(url); }

bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout = 5000ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return done();
}

size_t run_client(const StreamClientOptions& o, Collected& c, const std::function<bool()>& until) {
  MjpegStreamClient client(
      o,
      [&](MjpegFrame&&, const FrameTiming&) {
        std::lock_guard<std::mutex> lock(c.mutex);
        ++c.frames;
      },
      [&](const std::string& message, bool) {
        std::lock_guard<std::mutex> lock(c.mutex);
        c.messages += message + "\n";
      });
  client.start();
  wait_until(until);
  client.stop();
  std::lock_guard<std::mutex> lock(c.mutex);
  return c.frames;
}

}  // namespace

TEST(DigestAuth, RightCredentialsStreamFromTheUrlOrTheOptions) {
  DigestCamera camera;
  {
    Collected c;
    const auto frames = run_client(options_for(camera.url("admin:digest-pass-42@")), c, [&] {
      std::lock_guard<std::mutex> lock(c.mutex);
      return c.frames >= 5;
    });
    EXPECT_GE(frames, 5u) << c.messages;
    EXPECT_EQ(c.messages.find("digest-pass-42"), std::string::npos) << c.messages;
  }
  {
    Collected c;
    auto o = options_for(camera.url());
    o.username = "admin";
    o.password = "digest-pass-42";
    EXPECT_GE(run_client(o, c,
                         [&] {
                           std::lock_guard<std::mutex> lock(c.mutex);
                           return c.frames >= 5;
                         }),
              5u)
        << c.messages;
  }
  EXPECT_GE(camera.streams(), 2);
  EXPECT_GE(camera.challenges(), 2);  // the client did answer a digest challenge, not send basic
}

TEST(DigestAuth, WrongPasswordIsA401ThatNeverShowsThePassword) {
  DigestCamera camera;
  Collected c;
  const auto frames = run_client(options_for(camera.url("admin:not-the-password-77@")), c, [&] {
    std::lock_guard<std::mutex> lock(c.mutex);
    return c.messages.find("401") != std::string::npos;
  });
  EXPECT_EQ(frames, 0u);
  EXPECT_NE(c.messages.find("HTTP 401"), std::string::npos) << c.messages;
  EXPECT_EQ(c.messages.find("not-the-password-77"), std::string::npos) << c.messages;
  EXPECT_EQ(camera.streams(), 0);
}
