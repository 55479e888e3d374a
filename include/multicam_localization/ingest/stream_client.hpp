// HTTP MJPEG stream client on libcurl: connects to a camera's multipart/x-mixed-replace URL (or
// polls a single-JPEG snapshot URL), feeds MjpegParser and hands out frames on its own thread.
// Never gives up: on a refused connection, an HTTP error, a dropped connection, a stall (no byte
// for stall_timeout_s) or a stream that makes no progress (bytes flow but no complete frame for
// stall_timeout_s, or in max_bytes_without_frame) it reconnects with capped exponential backoff,
// and says why through the status callback. Credentials (from the URL's user:password@ or the options) are sent with
// HTTP basic or digest auth and never appear in a message (see redact_url()).
#pragma once

#include "multicam_localization/ingest/frame_timing.hpp"
#include "multicam_localization/ingest/mjpeg_parser.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace mcl::ingest {

struct StreamClientOptions {
  std::string url;       // http://[user:password@]host:port/path
  std::string username;  // override the URL's credentials when non-empty
  std::string password;
  double connect_timeout_s = 3.0;
  double stall_timeout_s = 2.0;  // connected but no byte, or no complete frame, for this long: reconnect
  // Bytes received without a complete frame before the connection is given up; 0: 4 x
  // parser.max_frame_bytes (a stream of garbage on a fast link reconnects before stall_timeout_s).
  size_t max_bytes_without_frame = 0;
  double reconnect_initial_s = 0.1;  // first retry delay; doubles per failed attempt...
  double reconnect_max_s = 1.0;      // ...up to this
  // The URL serves single JPEGs (e.g. /?action=snapshot): poll it at this rate. Also used when a
  // stream URL turns out to answer image/jpeg. Must be > 0.
  double snapshot_rate_hz = 10.0;
  bool force_snapshot = false;  // treat the URL as a snapshot URL whatever it answers
  MjpegParserOptions parser;
};

struct StreamClientStats {
  uint64_t frames = 0;
  uint64_t bytes = 0;
  uint64_t connects = 0;         // responses that started a stream (HTTP 2xx with a usable type)
  uint64_t reconnects = 0;       // attempts after the first one
  uint64_t failed_attempts = 0;  // refused, timed out, HTTP error, wrong content type
  uint64_t stalls = 0;
  uint64_t no_frame_timeouts = 0;  // connections given up: bytes flowed but no complete frame
  long last_http_status = 0;
  bool connected = false;
  std::string last_error;          // "" until something went wrong; credentials redacted
  double last_frame_steady_s = 0;  // 0: no frame yet
  MjpegParserStats parser;         // summed over connections
};

class MjpegStreamClient {
 public:
  using FrameCallback = std::function<void(MjpegFrame&& frame, const FrameTiming& timing)>;
  // Human-readable state changes ("connected to ...", "HTTP 401 from ...", "stalled ..."), with
  // `is_error` for the failures. Called on the client thread; keep it short.
  using StatusCallback = std::function<void(const std::string& message, bool is_error)>;

  // Throws std::invalid_argument for an unusable URL or option (not http(s), bad timeouts).
  MjpegStreamClient(StreamClientOptions options, FrameCallback on_frame, StatusCallback on_status = {});
  ~MjpegStreamClient();  // stop()
  MjpegStreamClient(const MjpegStreamClient&) = delete;
  MjpegStreamClient& operator=(const MjpegStreamClient&) = delete;

  void start();  // starts the background thread (idempotent)
  void stop();   // interrupts any transfer or backoff wait and joins; idempotent, fast (< ~100 ms)

  /// A snapshot of the counters, parser stats summed over connections (thread-safe).
  StreamClientStats stats() const;
  /// The options as given to the constructor.
  const StreamClientOptions& options() const;

  // The URL with any user:password@ replaced by "***@": the only form of a URL we ever print.
  static std::string redact_url(const std::string& url);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mcl::ingest
