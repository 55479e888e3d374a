// A hostile camera for the fault-injection tests: a plain TCP server on 127.0.0.1 (kernel-picked
// port) that hands every connection to a test-written handler, which sends whatever bytes it likes
// (garbage, lying headers, a drip, an early close). Real sockets, so the client under test goes
// through libcurl and the kernel exactly as it would against a broken camera.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace ingest_test {

class HostileServer {
 public:
  // handler(fd, n): serve connection number n (0, 1, ...) on fd; return to close it. Handlers must
  // stop when send_all() fails (the server closes every socket when it is destroyed).
  using Handler = std::function<void(int fd, int connection)>;

  explicit HostileServer(Handler handler) : handler_(std::move(handler)) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    if (listen_fd_ < 0 || ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
        ::listen(listen_fd_, 16) != 0) {
      throw std::runtime_error("HostileServer: cannot listen on 127.0.0.1");
    }
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    accept_thread_ = std::thread([this] { accept_loop(); });
  }

  ~HostileServer() {
    stopping_ = true;
    ::shutdown(listen_fd_, SHUT_RDWR);
    ::close(listen_fd_);
    accept_thread_.join();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (int fd : fds_) ::shutdown(fd, SHUT_RDWR);
    }
    for (auto& t : threads_) t.join();
    for (int fd : fds_) ::close(fd);
  }

  int port() const { return port_; }
  std::string url(const std::string& path = "/stream") const {
    return "http://127.0.0.1:" + std::to_string(port_) + path;
  }
  int connections() const { return connections_; }
  bool stopping() const { return stopping_; }

 private:
  void accept_loop() {
    while (!stopping_) {
      const int fd = ::accept(listen_fd_, nullptr, nullptr);
      if (fd < 0) {
        if (stopping_) return;
        continue;
      }
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      const int n = connections_++;
      std::lock_guard<std::mutex> lock(mutex_);
      fds_.push_back(fd);
      threads_.emplace_back([this, fd, n] {
        handler_(fd, n);
        ::shutdown(fd, SHUT_RDWR);  // closed for the client; the fd is released in the destructor
      });
    }
  }

  Handler handler_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<int> connections_{0};
  std::thread accept_thread_;
  std::mutex mutex_;
  std::vector<int> fds_;
  std::vector<std::thread> threads_;
};

// false once the peer has gone (or the server is closing).
inline bool send_all(int fd, const std::string& bytes) {
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

inline bool send_all(int fd, const std::vector<uint8_t>& bytes) {
  return send_all(fd, std::string(bytes.begin(), bytes.end()));
}

// Reads the request up to its blank line (the client's request is not checked).
inline void read_request(int fd) {
  std::string got;
  char c;
  while (got.size() < 65536 && ::recv(fd, &c, 1, 0) == 1) {
    got += c;
    if (got.size() >= 4 && got.compare(got.size() - 4, 4, "\r\n\r\n") == 0) return;
  }
}

inline std::string multipart_response_header(const std::string& boundary = "frame") {
  return "HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=" + boundary +
         "\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n";
}

// One part: delimiter line, headers (Content-Length = `announced`, or the body's size; none when
// `with_length` is false), body, CRLF.
inline std::string mjpeg_part(const std::vector<uint8_t>& body, std::optional<uint64_t> announced = std::nullopt,
                              bool with_length = true, const std::string& boundary = "frame") {
  std::string p = "--" + boundary + "\r\nContent-Type: image/jpeg\r\n";
  if (with_length) p += "Content-Length: " + std::to_string(announced ? *announced : body.size()) + "\r\n";
  p += "\r\n";
  p.append(body.begin(), body.end());
  return p + "\r\n";
}

inline void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

}  // namespace ingest_test
