// A small MJPEG-over-HTTP server (cpp-httplib) that speaks the same wire format as mjpg-streamer
// and ustreamer: multipart/x-mixed-replace on "/" and "/?action=stream", a single JPEG on
// "/?action=snapshot". The owner pushes already-encoded JPEG frames with publish(); every connected
// client gets the newest frame (slow clients skip frames instead of queueing them). Used by the
// simulator to serve rendered cameras and by tests/benchmarks as a real local camera.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace mcl::ingest {

struct MjpegServerOptions {
  // Loopback by default: the simulator and tests never expose a port to the network.
  std::string bind_address = "127.0.0.1";
  int port = 0;                       // 0: let the kernel pick a free port (see MjpegServer::port())
  std::string boundary = "mclframe";  // sent without the leading "--" in the Content-Type
  // false: parts carry no Content-Length (some cameras do this); clients must find the boundary.
  bool send_content_length = true;
  // Optional HTTP basic auth; empty username: no auth. Wrong/missing credentials get 401.
  std::string username;
  std::string password;
  int max_clients = 16;  // worker threads; each streaming client holds one
};

struct MjpegServerStats {
  uint64_t frames_published = 0;
  uint64_t parts_sent = 0;  // summed over clients
  uint64_t bytes_sent = 0;
  uint64_t requests = 0;
  size_t clients_streaming = 0;
};

// publish() stamp for a frame sent without X-Timestamp.
inline constexpr double kNoTimestamp = std::numeric_limits<double>::quiet_NaN();

class MjpegServer {
 public:
  // Binds and starts serving in a background thread. Throws std::runtime_error if the address
  // cannot be bound (port in use, bad address).
  explicit MjpegServer(MjpegServerOptions options = {});
  ~MjpegServer();  // stop()
  MjpegServer(const MjpegServer&) = delete;
  MjpegServer& operator=(const MjpegServer&) = delete;

  // The bound port (the chosen one when options.port was 0).
  int port() const;
  // http://<bind_address>:<port>/?action=stream and .../?action=snapshot
  std::string stream_url() const;
  std::string snapshot_url() const;

  // Makes `jpeg` the current frame; streaming clients get it as their next part with
  // "X-Timestamp: <stamp_s>" (seconds, microsecond resolution), or no X-Timestamp header at all when
  // stamp_s is not finite (kNoTimestamp: a camera that sends none). Thread-safe. The bytes are not
  // validated: serving broken JPEGs is how tests exercise the clients' error paths.
  void publish(const uint8_t* jpeg, size_t size, double stamp_s);
  void publish(std::vector<uint8_t> jpeg, double stamp_s);

  // Closes every connection and the listening socket; returns once all worker threads are done.
  // Idempotent. A new MjpegServer can then bind the same port.
  void stop();
  bool running() const;

  /// A snapshot of the counters (thread-safe).
  MjpegServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mcl::ingest
