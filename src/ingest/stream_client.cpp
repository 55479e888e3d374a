#include "multicam_localization/ingest/stream_client.hpp"

#include <curl/curl.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

namespace mcl::ingest {

namespace {

double steady_now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double wall_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

void global_init() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

// What one connection attempt learnt, filled by curl's callbacks on the client thread.
struct Transfer {
  long status = 0;
  std::string content_type;
  std::optional<size_t> content_length;
  std::optional<double> timestamp_s, timestamp_monotonic_s;
  std::vector<std::pair<std::string, std::string>> headers;
  enum class Mode { kUnknown, kMultipart, kSnapshot, kErrorBody, kRejected } mode = Mode::kUnknown;
  std::unique_ptr<MjpegParser> parser;
  std::vector<uint8_t> snapshot;
  std::string error_body;
  std::string abort_reason;  // why we aborted from a callback
  uint64_t frames = 0;
  double last_byte_steady_s = 0;
  // Progress: when the body started or the last frame came, and the bytes since then.
  double progress_steady_s = 0;
  uint64_t bytes_since_frame = 0;
};

std::string megabytes(uint64_t bytes) {
  if (bytes < 100000) return std::to_string(bytes) + " bytes";
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

}  // namespace

struct MjpegStreamClient::Impl {
  StreamClientOptions options;
  FrameCallback on_frame;
  StatusCallback on_status;
  std::string safe_url;

  std::thread thread;
  std::atomic<bool> stopping{false};
  std::mutex wait_mutex;
  std::condition_variable wake;
  CURLM* multi = nullptr;
  std::mutex multi_mutex;  // guards `multi` for curl_multi_wakeup from stop()

  mutable std::mutex stats_mutex;
  StreamClientStats stats;
  MjpegParserStats finished_parser_stats;  // of closed connections

  Transfer* transfer = nullptr;

  void status(const std::string& message, bool is_error) {
    if (is_error) {
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.last_error = message;
    }
    if (on_status) on_status(message, is_error);
  }

  void deliver(MjpegFrame&& frame) {
    FrameTiming timing{wall_now_s(), steady_now_s()};
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++stats.frames;
      stats.last_frame_steady_s = timing.receipt_steady_s;
    }
    ++transfer->frames;
    transfer->progress_steady_s = timing.receipt_steady_s;
    transfer->bytes_since_frame = 0;
    if (on_frame) on_frame(std::move(frame), timing);
  }

  void update_parser_stats() {
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.parser = finished_parser_stats;
    if (transfer && transfer->parser) stats.parser += transfer->parser->stats();
  }

  // Why a connection that sends bytes but no frame is given up (in words a user can act on).
  std::string no_progress_reason(const Transfer& t, double seconds) const {
    std::string reason;
    if (t.mode == Transfer::Mode::kMultipart && t.parser && t.parser->stats().delimiters == 0) {
      reason = "no frame boundary in " + megabytes(t.bytes_since_frame) + " from " + safe_url;
    } else {
      reason = "no complete frame in " + megabytes(t.bytes_since_frame) + " from " + safe_url;
    }
    char span[32];
    std::snprintf(span, sizeof span, "%.1f", seconds);
    reason += std::string(" over ") + span + " s";
    if (t.parser) {
      const MjpegParserStats& p = t.parser->stats();
      if (p.dropped_parts() > 0) {
        reason += " (dropped parts: " + std::to_string(p.oversize_parts) + " over max_frame_bytes " +
                  std::to_string(options.parser.max_frame_bytes) + ", " + std::to_string(p.malformed_parts) +
                  " malformed, " + std::to_string(p.content_length_mismatches) + " Content-Length mismatches, " +
                  std::to_string(p.missing_eoi_parts) + " without EOI)";
      }
    }
    return reason + "; reconnecting";
  }

  // Decides, once the headers are in, what the body is.
  void classify() {
    Transfer& t = *transfer;
    if (t.mode != Transfer::Mode::kUnknown) return;
    if (t.status < 200 || t.status >= 300) {
      t.mode = Transfer::Mode::kErrorBody;
      return;
    }
    const std::string type = lower(t.content_type);
    if (!options.force_snapshot && type.rfind("multipart/", 0) == 0) {
      t.mode = Transfer::Mode::kMultipart;
      t.parser = std::make_unique<MjpegParser>(MjpegParser::boundary_from_content_type(t.content_type), options.parser);
    } else if (options.force_snapshot || type.rfind("image/jpeg", 0) == 0 || type.rfind("image/jpg", 0) == 0) {
      t.mode = Transfer::Mode::kSnapshot;
    } else {
      t.mode = Transfer::Mode::kRejected;
      t.abort_reason = safe_url + " answers Content-Type '" + t.content_type +
                       "', not an MJPEG stream (multipart/x-mixed-replace) or a JPEG; check the URL "
                       "(mjpg-streamer: /?action=stream, ustreamer: /stream)";
      return;
    }
    t.progress_steady_s = steady_now_s();
    // Counted here, before the first frame is delivered, so stats() never shows a frame of a
    // connection it has not counted yet. A run of snapshot polls counts as one connection.
    const bool new_session = t.mode == Transfer::Mode::kMultipart || !snapshot_session;
    snapshot_session = t.mode == Transfer::Mode::kSnapshot;
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      if (new_session) ++stats.connects;
      stats.connected = true;
      stats.last_http_status = t.status;
    }
    if (new_session) {
      status((t.mode == Transfer::Mode::kMultipart ? "connected to " : "polling snapshots from ") + safe_url, false);
    }
  }

  static size_t on_header(char* data, size_t size, size_t count, void* user) {
    auto* self = static_cast<Impl*>(user);
    Transfer& t = *self->transfer;
    const std::string line(data, size * count);
    t.last_byte_steady_s = steady_now_s();
    if (line.rfind("HTTP/", 0) == 0) {  // a new response (after a redirect or an auth challenge)
      const size_t space = line.find(' ');
      t.status = space == std::string::npos ? 0 : std::atol(line.c_str() + space + 1);
      t.content_type.clear();
      t.content_length.reset();
      t.timestamp_s.reset();
      t.timestamp_monotonic_s.reset();
      t.headers.clear();
      return size * count;
    }
    const size_t colon = line.find(':');
    if (colon == std::string::npos) return size * count;
    const std::string name = trim(line.substr(0, colon));
    const std::string value = trim(line.substr(colon + 1));
    const std::string key = lower(name);
    char* end = nullptr;
    if (key == "content-type") {
      t.content_type = value;
    } else if (key == "content-length") {
      t.content_length = static_cast<size_t>(std::strtoull(value.c_str(), nullptr, 10));
    } else if (key == "x-timestamp") {
      const double v = std::strtod(value.c_str(), &end);
      if (end != value.c_str() && std::isfinite(v)) t.timestamp_s = v;
    } else if (key == "x-timestamp-monotonic") {
      const double v = std::strtod(value.c_str(), &end);
      if (end != value.c_str() && std::isfinite(v)) t.timestamp_monotonic_s = v;
    }
    t.headers.emplace_back(name, value);
    return size * count;
  }

  static size_t on_body(char* data, size_t size, size_t count, void* user) {
    auto* self = static_cast<Impl*>(user);
    Transfer& t = *self->transfer;
    const size_t n = size * count;
    t.last_byte_steady_s = steady_now_s();
    {
      std::lock_guard<std::mutex> lock(self->stats_mutex);
      self->stats.bytes += n;
    }
    self->classify();
    t.bytes_since_frame += n;
    switch (t.mode) {
      case Transfer::Mode::kMultipart:
        try {
          t.parser->feed(reinterpret_cast<const uint8_t*>(data), n,
                         [self](MjpegFrame&& f) { self->deliver(std::move(f)); });
        } catch (const std::exception& e) {  // a throwing frame callback must not unwind through curl
          t.abort_reason = std::string("frame callback failed: ") + e.what();
          return 0;
        }
        self->update_parser_stats();
        return n;
      case Transfer::Mode::kSnapshot:
        if (t.snapshot.size() + n > self->options.parser.max_frame_bytes) {
          t.abort_reason =
              "snapshot larger than max_frame_bytes (" + std::to_string(self->options.parser.max_frame_bytes) + ")";
          std::lock_guard<std::mutex> lock(self->stats_mutex);
          ++self->stats.parser.oversize_parts;
          ++self->finished_parser_stats.oversize_parts;
          return 0;
        }
        t.snapshot.insert(t.snapshot.end(), data, data + n);
        return n;
      case Transfer::Mode::kErrorBody:
        if (t.error_body.size() < 300) t.error_body.append(data, std::min(n, 300 - t.error_body.size()));
        return n;
      default:
        return 0;  // rejected: abort
    }
  }

  // An easy handle for one request to options.url, its callbacks on this Impl.
  CURL* make_easy(char* errbuf) {
    CURL* easy = curl_easy_init();
    curl_easy_setopt(easy, CURLOPT_URL, options.url.c_str());
    curl_easy_setopt(easy, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(easy, CURLOPT_TCP_NODELAY, 1L);
    curl_easy_setopt(easy, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(options.connect_timeout_s * 1000));
    curl_easy_setopt(easy, CURLOPT_FOLLOWLOCATION, 1L);
    curl_easy_setopt(easy, CURLOPT_MAXREDIRS, 3L);
    curl_easy_setopt(easy, CURLOPT_HTTPAUTH, static_cast<long>(CURLAUTH_BASIC | CURLAUTH_DIGEST));
    if (!options.username.empty()) {
      curl_easy_setopt(easy, CURLOPT_USERNAME, options.username.c_str());
      curl_easy_setopt(easy, CURLOPT_PASSWORD, options.password.c_str());
    }
    curl_easy_setopt(easy, CURLOPT_USERAGENT, "multicam_localization-mjpeg_camera/0.1");
    curl_easy_setopt(easy, CURLOPT_HEADERFUNCTION, &Impl::on_header);
    curl_easy_setopt(easy, CURLOPT_HEADERDATA, this);
    curl_easy_setopt(easy, CURLOPT_WRITEFUNCTION, &Impl::on_body);
    curl_easy_setopt(easy, CURLOPT_WRITEDATA, this);
    curl_easy_setopt(easy, CURLOPT_ERRORBUFFER, errbuf);
    curl_easy_setopt(easy, CURLOPT_BUFFERSIZE, 256L * 1024);
    return easy;
  }

  // How a transfer ended: curl's result, or the watchdog's verdict.
  struct TransferEnd {
    CURLcode result = CURLE_OK;
    bool stalled = false;
    std::string no_progress;  // why bytes flowed without frames ("" = they did not)
  };

  // Drives the multi handle until the transfer ends, stalls, stops making frames, or stop().
  TransferEnd run_transfer(Transfer& t) {
    TransferEnd end;
    t.last_byte_steady_s = steady_now_s();
    const uint64_t max_bytes_without_frame =
        options.max_bytes_without_frame ? options.max_bytes_without_frame : 4 * options.parser.max_frame_bytes;
    while (!stopping) {
      int running = 0;
      curl_multi_perform(multi, &running);
      int queued = 0;
      bool done = false;
      while (CURLMsg* msg = curl_multi_info_read(multi, &queued)) {
        if (msg->msg == CURLMSG_DONE) {
          end.result = msg->data.result;
          done = true;
        }
      }
      if (done) break;
      // Stall: the connect phase has its own timeout; after it, the server must keep sending.
      const double silent = steady_now_s() - t.last_byte_steady_s;
      if (silent > options.stall_timeout_s + (t.status == 0 ? options.connect_timeout_s : 0.0)) {
        end.stalled = true;
        break;
      }
      // Progress: bytes that never make a frame (garbage, no boundary, endless parts) are a
      // failure too, or a broken camera would hold the connection forever.
      if (t.mode == Transfer::Mode::kMultipart || t.mode == Transfer::Mode::kSnapshot) {
        // "While bytes flow": a connection gone silent is left to the stall check above.
        const double frameless_s = steady_now_s() - t.progress_steady_s;
        const bool flowing = steady_now_s() - t.last_byte_steady_s < 0.5 * options.stall_timeout_s;
        if ((frameless_s > options.stall_timeout_s && flowing) || t.bytes_since_frame > max_bytes_without_frame) {
          end.no_progress = no_progress_reason(t, frameless_s);
          break;
        }
      }
      curl_multi_poll(multi, nullptr, 0, 50, nullptr);
    }
    return end;
  }

  // A snapshot URL's body as one frame; a body that is not a complete JPEG (SOI..EOI) is counted.
  void deliver_snapshot(Transfer& t) {
    MjpegFrame frame;
    frame.data = std::move(t.snapshot);
    frame.content_type = t.content_type;
    frame.content_length = t.content_length;
    frame.timestamp_s = t.timestamp_s;
    frame.timestamp_monotonic_s = t.timestamp_monotonic_s;
    frame.headers = t.headers;
    // Complete means SOI..EOI (curl already refused a body shorter than its Content-Length).
    const auto& d = frame.data;
    const bool soi = d.size() >= 2 && d[0] == 0xFF && d[1] == 0xD8;
    const bool eoi = d.size() >= 4 && d[d.size() - 2] == 0xFF && d[d.size() - 1] == 0xD9;
    if (!options.parser.require_jpeg || (soi && eoi)) {
      deliver(std::move(frame));
    } else {
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++(soi ? finished_parser_stats.missing_eoi_parts : finished_parser_stats.malformed_parts);
    }
  }

  // What a user reads about a transfer that ended without success (and the stall / no-frame counts).
  std::string failure_reason(const Transfer& t, const TransferEnd& end, long status_code, const char* errbuf) {
    std::string reason;
    if (end.stalled) {
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++stats.stalls;
      reason = "no data from " + safe_url + " for " + std::to_string(options.stall_timeout_s) + " s (stalled)";
    }
    if (reason.empty() && !end.no_progress.empty()) {
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++stats.no_frame_timeouts;
      reason = end.no_progress;
    }
    // An error status with an empty body (a bare 401 challenge, common for digest cameras) never
    // reached the body callback that sets error_body mode.
    const bool http_error = t.mode == Transfer::Mode::kErrorBody || (status_code >= 400 && t.frames == 0);
    if (reason.empty() && http_error) {
      reason = "HTTP " + std::to_string(status_code) + " from " + safe_url;
      if (status_code == 401)
        reason += ": wrong or missing credentials (set them in the URL or the username/password parameters)";
      else if (status_code == 403)
        reason += ": forbidden";
      else if (status_code == 404)
        reason += ": no stream at this path (mjpg-streamer: /?action=stream)";
      const std::string body = trim(t.error_body);
      if (!body.empty() && body.size() < 200 && body.find('<') == std::string::npos) reason += " (" + body + ")";
    }
    if (reason.empty() && !t.abort_reason.empty()) reason = t.abort_reason;
    if (reason.empty() && end.result != CURLE_OK) {
      reason = std::string(curl_easy_strerror(end.result)) + " (" + safe_url + ")";
      // errbuf may quote the host but never the password; still, redact any URL curl put in it.
      if (errbuf[0]) reason = redact_url(errbuf) + " (" + safe_url + ")";
    }
    if (reason.empty()) reason = "connection to " + safe_url + " closed by the server";
    return reason;
  }

  // Runs one request to completion (or stall/stop). Returns true if it delivered a frame.
  bool attempt() {
    Transfer t;
    transfer = &t;
    char errbuf[CURL_ERROR_SIZE] = {0};
    CURL* easy = make_easy(errbuf);
    curl_multi_add_handle(multi, easy);
    const TransferEnd end = run_transfer(t);
    long status_code = t.status;
    curl_easy_getinfo(easy, CURLINFO_RESPONSE_CODE, &status_code);
    curl_multi_remove_handle(multi, easy);
    curl_easy_cleanup(easy);

    if (t.mode == Transfer::Mode::kSnapshot && !stopping && end.result == CURLE_OK && !t.snapshot.empty())
      deliver_snapshot(t);
    if (t.parser) finished_parser_stats += t.parser->stats();
    transfer = nullptr;
    update_parser_stats();
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.connected = false;
      if (status_code) stats.last_http_status = status_code;
    }
    last_snapshot_ok = false;
    snapshot_session = false;
    if (stopping) return t.frames > 0;

    last_snapshot_ok = t.mode == Transfer::Mode::kSnapshot && end.result == CURLE_OK && t.frames > 0;
    if (last_snapshot_ok) return true;
    const std::string reason = failure_reason(t, end, status_code, errbuf);
    if (t.frames == 0) {
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++stats.failed_attempts;
    }
    status(reason, true);
    return t.frames > 0;
  }

  // Sleeps up to `seconds`; returns false if stop() interrupted it.
  bool wait(double seconds) {
    std::unique_lock<std::mutex> lock(wait_mutex);
    return !wake.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return stopping.load(); });
  }

  void run() {
    double backoff = options.reconnect_initial_s;
    bool first = true;
    double next_poll = 0;
    while (!stopping) {
      if (!first) {
        std::lock_guard<std::mutex> lock(stats_mutex);
        ++stats.reconnects;
      }
      first = false;
      const double started = steady_now_s();
      const bool got_frames = attempt();
      if (stopping) break;
      if (last_snapshot_ok) {
        // Polling a snapshot URL: not a reconnect, just the next request at the configured rate.
        backoff = options.reconnect_initial_s;
        next_poll = started + 1.0 / options.snapshot_rate_hz;
        const double delay = next_poll - steady_now_s();
        if (delay > 0 && !wait(delay)) break;
        first = true;
        continue;
      }
      if (got_frames) backoff = options.reconnect_initial_s;
      if (!wait(backoff)) break;
      backoff = std::min(backoff * 2, options.reconnect_max_s);
    }
  }

  bool last_snapshot_ok = false;  // the last attempt was a successful snapshot poll
  bool snapshot_session = false;  // polling snapshots successfully since the last failure
};

MjpegStreamClient::MjpegStreamClient(StreamClientOptions options, FrameCallback on_frame, StatusCallback on_status)
    : impl_(std::make_unique<Impl>()) {
  global_init();
  const std::string scheme =
      lower(options.url.substr(0, options.url.find("://") == std::string::npos ? 0 : options.url.find("://")));
  if (scheme != "http" && scheme != "https") {
    throw std::invalid_argument("stream URL must start with http:// or https://, got '" + redact_url(options.url) +
                                "'");
  }
  if (!(options.connect_timeout_s > 0) || !(options.stall_timeout_s > 0)) {
    throw std::invalid_argument("connect_timeout_s and stall_timeout_s must be > 0");
  }
  if (!(options.reconnect_initial_s > 0) || options.reconnect_max_s < options.reconnect_initial_s) {
    throw std::invalid_argument("reconnect delays must satisfy 0 < reconnect_initial_s <= reconnect_max_s");
  }
  if (!(options.snapshot_rate_hz > 0)) throw std::invalid_argument("snapshot_rate_hz must be > 0");
  if (options.parser.max_frame_bytes == 0) throw std::invalid_argument("max_frame_bytes must be > 0");
  impl_->options = std::move(options);
  impl_->on_frame = std::move(on_frame);
  impl_->on_status = std::move(on_status);
  impl_->safe_url = redact_url(impl_->options.url);
}

MjpegStreamClient::~MjpegStreamClient() { stop(); }

void MjpegStreamClient::start() {
  if (impl_->thread.joinable()) return;
  impl_->stopping = false;
  {
    std::lock_guard<std::mutex> lock(impl_->multi_mutex);
    impl_->multi = curl_multi_init();
  }
  impl_->thread = std::thread([this] { impl_->run(); });
}

void MjpegStreamClient::stop() {
  if (!impl_->thread.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(impl_->wait_mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  {
    std::lock_guard<std::mutex> lock(impl_->multi_mutex);
    if (impl_->multi) curl_multi_wakeup(impl_->multi);
  }
  impl_->thread.join();
  std::lock_guard<std::mutex> lock(impl_->multi_mutex);
  curl_multi_cleanup(impl_->multi);
  impl_->multi = nullptr;
}

StreamClientStats MjpegStreamClient::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats;
}

const StreamClientOptions& MjpegStreamClient::options() const { return impl_->options; }

std::string MjpegStreamClient::redact_url(const std::string& url) {
  std::string out = url;
  size_t search = 0;
  while ((search = out.find("://", search)) != std::string::npos) {
    const size_t authority = search + 3;
    const size_t end = out.find_first_of("/?#", authority);
    const size_t at = out.rfind('@', end == std::string::npos ? std::string::npos : end);
    if (at != std::string::npos && at >= authority && (end == std::string::npos || at < end)) {
      out.replace(authority, at - authority, "***");
    }
    search = authority;
  }
  return out;
}

}  // namespace mcl::ingest
