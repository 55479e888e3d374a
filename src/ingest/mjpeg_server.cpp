#include "multicam_localization/ingest/mjpeg_server.hpp"

#include <httplib.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace mcl::ingest {

namespace {

std::string base64_encode(const std::string& in) {
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    out += alphabet[(v >> 18) & 63];
    out += alphabet[(v >> 12) & 63];
    out += alphabet[(v >> 6) & 63];
    out += alphabet[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += alphabet[(v >> 18) & 63];
    out += alphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += alphabet[(v >> 18) & 63];
    out += alphabet[(v >> 12) & 63];
    out += alphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string format_stamp(double stamp_s) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.6f", stamp_s);
  return text;
}

// One published frame, pre-serialized as a complete multipart part so that each client sends it
// with a single write.
struct Frame {
  uint64_t sequence = 0;
  std::string part;  // "--boundary\r\n<headers>\r\n\r\n<jpeg>\r\n"
  size_t payload_offset = 0;
  size_t payload_size = 0;
  std::string stamp_text;
};

}  // namespace

struct MjpegServer::Impl {
  MjpegServerOptions options;
  httplib::Server http;
  std::thread listen_thread;
  int port = -1;
  std::string expected_authorization;  // "Basic <base64>" or empty

  mutable std::mutex mutex;
  std::condition_variable frame_arrived;
  std::shared_ptr<const Frame> frame;
  uint64_t next_sequence = 1;
  bool stopping = false;
  std::mutex stop_mutex;

  std::atomic<uint64_t> frames_published{0};
  std::atomic<uint64_t> parts_sent{0};
  std::atomic<uint64_t> bytes_sent{0};
  std::atomic<uint64_t> requests{0};
  std::atomic<size_t> clients_streaming{0};

  bool authorized(const httplib::Request& req, httplib::Response& res) const {
    if (expected_authorization.empty()) return true;
    if (req.get_header_value("Authorization") == expected_authorization) return true;
    res.status = 401;
    res.set_header("WWW-Authenticate", "Basic realm=\"multicam_localization\"");
    res.set_content("401 Unauthorized: this stream needs HTTP basic credentials\n", "text/plain");
    return false;
  }

  void serve_snapshot(httplib::Response& res) {
    std::shared_ptr<const Frame> current;
    {
      std::lock_guard<std::mutex> lock(mutex);
      current = frame;
    }
    if (!current) {
      res.status = 503;
      res.set_content("503 Service Unavailable: no frame published yet\n", "text/plain");
      return;
    }
    if (!current->stamp_text.empty()) res.set_header("X-Timestamp", current->stamp_text);
    res.set_header("Cache-Control", "no-store, no-cache, must-revalidate");
    res.set_content(current->part.data() + current->payload_offset, current->payload_size, "image/jpeg");
    ++parts_sent;
    bytes_sent += current->payload_size;
  }

  void serve_stream(httplib::Response& res) {
    res.set_header("Cache-Control", "no-store, no-cache, must-revalidate, pre-check=0, post-check=0, max-age=0");
    res.set_header("Pragma", "no-cache");
    ++clients_streaming;
    uint64_t last_sent = 0;
    res.set_content_provider(
        "multipart/x-mixed-replace;boundary=" + options.boundary,
        [this, last_sent](size_t /*offset*/, httplib::DataSink& sink) mutable {
          std::shared_ptr<const Frame> next;
          {
            std::unique_lock<std::mutex> lock(mutex);
            // Wake up regularly to notice a stop() or a client that went away.
            while (!stopping && (!frame || frame->sequence == last_sent)) {
              frame_arrived.wait_for(lock, std::chrono::milliseconds(100));
              if (!stopping && !sink.is_writable()) return false;
            }
            if (stopping) return false;
            next = frame;
          }
          last_sent = next->sequence;
          if (!sink.write(next->part.data(), next->part.size())) return false;
          ++parts_sent;
          bytes_sent += next->part.size();
          return true;
        },
        [this](bool /*success*/) { --clients_streaming; });
  }
};

MjpegServer::MjpegServer(MjpegServerOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& impl = *impl_;
  impl.options = std::move(options);
  if (impl.options.boundary.empty() || impl.options.boundary.size() > 70) {
    throw std::invalid_argument("MjpegServer: boundary must be 1..70 characters (RFC 2046)");
  }
  if (!impl.options.username.empty()) {
    impl.expected_authorization = "Basic " + base64_encode(impl.options.username + ":" + impl.options.password);
  }
  const int max_clients = std::max(2, impl.options.max_clients);
  impl.http.new_task_queue = [max_clients] { return new httplib::ThreadPool(static_cast<size_t>(max_clients)); };
  impl.http.set_tcp_nodelay(true);
  // SO_REUSEADDR only (httplib's default also sets SO_REUSEPORT, which would let a second server
  // silently share a busy port): a restarted server rebinds at once, a clash is reported.
  impl.http.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  impl.http.set_write_timeout(2, 0);
  impl.http.set_keep_alive_timeout(1);
  impl.http.Get("/", [this](const httplib::Request& req, httplib::Response& res) {
    ++impl_->requests;
    if (!impl_->authorized(req, res)) return;
    const std::string action = req.has_param("action") ? req.get_param_value("action") : "stream";
    if (action == "stream") {
      impl_->serve_stream(res);
    } else if (action == "snapshot") {
      impl_->serve_snapshot(res);
    } else {
      res.status = 404;
      res.set_content("404 Not Found: action must be 'stream' or 'snapshot'\n", "text/plain");
    }
  });
  impl.http.set_error_handler([this](const httplib::Request&, httplib::Response& res) {
    if (res.status == 404 && res.body.empty()) {
      res.set_content("404 Not Found: the stream is at /?action=stream, a single frame at /?action=snapshot\n",
                      "text/plain");
    }
  });

  const std::string& address = impl.options.bind_address;
  if (impl.options.port == 0) {
    impl.port = impl.http.bind_to_any_port(address);
  } else {
    impl.port = impl.http.bind_to_port(address, impl.options.port) ? impl.options.port : -1;
  }
  if (impl.port <= 0) {
    throw std::runtime_error("MjpegServer: cannot bind " + address + ":" + std::to_string(impl.options.port) +
                             " (port in use or address not local); use port 0 to pick a free port");
  }
  impl.listen_thread = std::thread([&impl] { impl.http.listen_after_bind(); });
  // httplib's stop() is a no-op until the accept loop runs: wait for it so stop() can never miss it.
  while (!impl.http.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

MjpegServer::~MjpegServer() { stop(); }

int MjpegServer::port() const { return impl_->port; }

std::string MjpegServer::stream_url() const {
  return "http://" + impl_->options.bind_address + ":" + std::to_string(impl_->port) + "/?action=stream";
}

std::string MjpegServer::snapshot_url() const {
  return "http://" + impl_->options.bind_address + ":" + std::to_string(impl_->port) + "/?action=snapshot";
}

void MjpegServer::publish(const uint8_t* jpeg, size_t size, double stamp_s) {
  auto next = std::make_shared<Frame>();
  // A non-finite stamp: a camera that sends no timestamp (many do not).
  if (std::isfinite(stamp_s)) next->stamp_text = format_stamp(stamp_s);
  std::string header = "--" + impl_->options.boundary + "\r\nContent-Type: image/jpeg\r\n";
  if (impl_->options.send_content_length) header += "Content-Length: " + std::to_string(size) + "\r\n";
  if (!next->stamp_text.empty()) header += "X-Timestamp: " + next->stamp_text + "\r\n";
  header += "\r\n";
  next->part.reserve(header.size() + size + 2);
  next->part = header;
  next->part.append(reinterpret_cast<const char*>(jpeg), size);
  next->part += "\r\n";
  next->payload_offset = header.size();
  next->payload_size = size;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    next->sequence = impl_->next_sequence++;
    impl_->frame = std::move(next);
  }
  ++impl_->frames_published;
  impl_->frame_arrived.notify_all();
}

void MjpegServer::publish(std::vector<uint8_t> jpeg, double stamp_s) { publish(jpeg.data(), jpeg.size(), stamp_s); }

void MjpegServer::stop() {
  std::lock_guard<std::mutex> stop_lock(impl_->stop_mutex);
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->frame_arrived.notify_all();
  impl_->http.stop();
  if (impl_->listen_thread.joinable()) impl_->listen_thread.join();
}

bool MjpegServer::running() const { return impl_->listen_thread.joinable() && impl_->http.is_running(); }

MjpegServerStats MjpegServer::stats() const {
  MjpegServerStats s;
  s.frames_published = impl_->frames_published;
  s.parts_sent = impl_->parts_sent;
  s.bytes_sent = impl_->bytes_sent;
  s.requests = impl_->requests;
  s.clients_streaming = impl_->clients_streaming;
  return s;
}

}  // namespace mcl::ingest
