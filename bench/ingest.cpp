// bench_ingest: the same local MJPEG stream (1280x720, ~80 kB frames of a real photo) read by
//  (a) our core path: libcurl + MjpegParser, passthrough (what image_raw/compressed costs) and
//      decoded with TurboJPEG (what image_raw costs), and
//  (b) cv::VideoCapture with the FFmpeg backend (what video_stream_opencv does),
// printing frames/s and CPU ms per frame of the reading process and the ratio; then our
// server-send -> frame-delivered latency p50/p95 at 30 fps, and 4 cameras x 30 fps sustained.
// The servers run in a forked child process so the reader's CPU time is the reader's alone.
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"
#include "multicam_localization/ingest/stream_client.hpp"

#include "bench_common.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#ifdef MCL_HAVE_LIBAV
extern "C" {
#include <libavcodec/avcodec.h>
#include <libswscale/swscale.h>
}
#endif

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <functional>
#include <mutex>
#include <thread>

using namespace mcl::ingest;

namespace {

const std::string kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";  // libopencv-doc

using bench::cpu_s;
using bench::steady_s;
using bench::wall_s;

// A 1280x720 frame of a real photograph, at the JPEG quality that gives ~80 kB (the lab's cameras).
std::vector<uint8_t> make_frame(int* quality_out) {
  cv::Mat photo = cv::imread(kOpenCvData + "/building.jpg", cv::IMREAD_COLOR);
  if (photo.empty()) photo = cv::imread(kOpenCvData + "/baboon.jpg", cv::IMREAD_COLOR);
  if (photo.empty()) {
    std::fprintf(stderr, "bench_ingest: opencv-doc example images not found\n");
    std::exit(1);
  }
  cv::Mat frame;
  cv::resize(photo, frame, cv::Size(1280, 720), 0, 0, cv::INTER_CUBIC);
  JpegEncoder encoder;
  std::vector<uint8_t> best;
  for (int q = 5; q <= 95; q += 1) {
    auto jpeg = encoder.encode(frame, q);
    if (best.empty() || std::abs(double(jpeg.size()) - 80e3) < std::abs(double(best.size()) - 80e3)) {
      best = std::move(jpeg);
      *quality_out = q;
    }
  }
  return best;
}

struct Child {
  pid_t pid = -1;
  std::vector<int> ports;
};

// Forks a process serving `cameras` MjpegServers, each publishing `frame` at `fps` with the wall
// clock as X-Timestamp. Returns once the ports are known.
Child spawn_servers(const std::vector<uint8_t>& frame, int cameras, double fps) {
  int fds[2];
  if (pipe(fds) != 0) std::exit(1);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    std::vector<std::unique_ptr<MjpegServer>> servers;
    for (int i = 0; i < cameras; ++i) {
      servers.push_back(std::make_unique<MjpegServer>());
      const int port = servers.back()->port();
      if (write(fds[1], &port, sizeof(port)) != sizeof(port)) _exit(1);
    }
    close(fds[1]);
    const double period = 1.0 / fps;
    double next = steady_s();
    for (;;) {  // killed by the parent
      for (auto& s : servers) s->publish(frame.data(), frame.size(), wall_s());
      next += period;
      const double delay = next - steady_s();
      if (delay > 0)
        std::this_thread::sleep_for(std::chrono::duration<double>(delay));
      else
        next = steady_s();
    }
  }
  close(fds[1]);
  Child child;
  child.pid = pid;
  for (int i = 0; i < cameras; ++i) {
    int port = 0;
    if (read(fds[0], &port, sizeof(port)) != sizeof(port)) std::exit(1);
    child.ports.push_back(port);
  }
  close(fds[0]);
  return child;
}

void kill_child(Child& child) {
  kill(child.pid, SIGKILL);
  waitpid(child.pid, nullptr, 0);
}

std::string url_of(int port) { return "http://127.0.0.1:" + std::to_string(port) + "/?action=stream"; }

struct Result {
  double fps = 0, cpu_ms = 0;
  long frames = 0;
  std::vector<double> latency_ms;
};

// Our path: one client per URL; every client counts `frames` frames after a warm-up frame.
Result read_ours(const std::vector<std::string>& urls, long frames, int decode_scale /* 0: passthrough */,
                 double max_seconds = 60, bool fast = false) {
  std::mutex mutex;
  std::condition_variable done;
  std::vector<long> counts(urls.size(), 0);
  std::vector<bool> warmed(urls.size(), false);
  long total = 0;
  const long wanted = frames * static_cast<long>(urls.size());
  Result r;
  double cpu0 = 0, t0 = 0;
  bool started = false;
  std::vector<std::unique_ptr<MjpegStreamClient>> clients;
  std::vector<std::unique_ptr<JpegDecoder>> decoders;
  std::vector<cv::Mat> images(urls.size());
  std::atomic<int> warm{0};
  for (size_t i = 0; i < urls.size(); ++i) {
    decoders.push_back(std::make_unique<JpegDecoder>());
    StreamClientOptions o;
    o.url = urls[i];
    clients.push_back(std::make_unique<MjpegStreamClient>(o, [&, i](MjpegFrame&& f, const FrameTiming& t) {
      if (decode_scale > 0) {
        DecodeOptions d;
        d.scale_denominator = decode_scale;
        d.fast_dct = d.fast_upsample = fast;
        decoders[i]->decode_into(f.data.data(), f.data.size(), images[i], d);
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (!warmed[i]) {  // one warm-up frame per client: connection set-up is not per-frame cost
        warmed[i] = true;
        if (++warm == static_cast<int>(urls.size())) {
          started = true;
          cpu0 = cpu_s();
          t0 = steady_s();
        }
        return;
      }
      if (!started || counts[i] >= frames) return;
      ++counts[i];
      if (f.timestamp_s) r.latency_ms.push_back((t.receipt_wall_s - *f.timestamp_s) * 1000.0);
      if (++total == wanted) done.notify_all();
    }));
  }
  for (auto& c : clients) c->start();
  {
    std::unique_lock<std::mutex> lock(mutex);
    done.wait_for(lock, std::chrono::duration<double>(max_seconds), [&] { return total >= wanted; });
  }
  const double cpu1 = cpu_s(), t1 = steady_s();
  for (auto& c : clients) c->stop();
  r.frames = total;
  r.fps = total / (t1 - t0);
  r.cpu_ms = (cpu1 - cpu0) * 1000.0 / std::max(1L, total);
  return r;
}

Result read_videocapture(const std::string& url, long frames) {
  Result r;
  cv::VideoCapture cap(url, cv::CAP_FFMPEG);
  if (!cap.isOpened()) {
    std::fprintf(stderr, "cv::VideoCapture(CAP_FFMPEG) cannot open %s\n", url.c_str());
    return r;
  }
  cv::Mat image;
  cap.read(image);  // warm-up (probing)
  const double cpu0 = cpu_s(), t0 = steady_s();
  for (long i = 0; i < frames; ++i) {
    if (!cap.read(image)) break;
    ++r.frames;
  }
  r.fps = r.frames / (steady_s() - t0);
  r.cpu_ms = (cpu_s() - cpu0) * 1000.0 / std::max(1L, r.frames);
  return r;
}

#ifdef MCL_HAVE_LIBAV
// What VideoCapture(CAP_FFMPEG) runs per frame once the bytes are in: FFmpeg's MJPEG decoder on
// one thread, then swscale to bgr24 with the flags OpenCV's backend uses (SWS_BICUBIC).
class FfmpegBgrDecoder {
 public:
  FfmpegBgrDecoder() {
    const AVCodec* codec = avcodec_find_decoder(AV_CODEC_ID_MJPEG);
    context_ = codec ? avcodec_alloc_context3(codec) : nullptr;
    if (context_) context_->thread_count = 1;
    ok_ = context_ && avcodec_open2(context_, codec, nullptr) == 0;
    packet_ = av_packet_alloc();
    picture_ = av_frame_alloc();
  }
  ~FfmpegBgrDecoder() {
    sws_freeContext(sws_);
    av_frame_free(&picture_);
    av_packet_free(&packet_);
    avcodec_free_context(&context_);
  }
  FfmpegBgrDecoder(const FfmpegBgrDecoder&) = delete;
  FfmpegBgrDecoder& operator=(const FfmpegBgrDecoder&) = delete;

  // `data` must have AV_INPUT_BUFFER_PADDING_SIZE readable zero bytes after its `size` (FFmpeg's
  // bitstream reader reads ahead); the packet refers to it without a copy.
  bool decode(const uint8_t* data, size_t size, cv::Mat& bgr) {
    if (!ok_) return false;
    packet_->data = const_cast<uint8_t*>(data);
    packet_->size = static_cast<int>(size);
    const bool decoded = avcodec_send_packet(context_, packet_) == 0 && avcodec_receive_frame(context_, picture_) == 0;
    packet_->data = nullptr;
    packet_->size = 0;
    if (!decoded) return false;
    sws_ = sws_getCachedContext(sws_, picture_->width, picture_->height, static_cast<AVPixelFormat>(picture_->format),
                                picture_->width, picture_->height, AV_PIX_FMT_BGR24, SWS_BICUBIC, nullptr, nullptr,
                                nullptr);
    bgr.create(picture_->height, picture_->width, CV_8UC3);
    uint8_t* planes[4] = {bgr.data, nullptr, nullptr, nullptr};
    int strides[4] = {static_cast<int>(bgr.step[0]), 0, 0, 0};
    sws_scale(sws_, picture_->data, picture_->linesize, 0, picture_->height, planes, strides);
    return true;
  }

 private:
  AVCodecContext* context_ = nullptr;
  AVPacket* packet_ = nullptr;
  AVFrame* picture_ = nullptr;
  SwsContext* sws_ = nullptr;
  bool ok_ = false;
};
#endif

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * (v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  const long frames = argc > 1 ? std::atol(argv[1]) : 300;
  int quality = 0;
  const std::vector<uint8_t> frame = make_frame(&quality);
  std::printf("stream: 1280x720 building.jpg at JPEG quality %d = %.1f kB/frame, served from a child process\n",
              quality, frame.size() / 1000.0);

  // Throughput: the server publishes at 200 fps; each reader takes what it can.
  Child fast = spawn_servers(frame, 1, 200.0);
  const std::string url = url_of(fast.ports[0]);
  const Result pass = read_ours({url}, frames, 0);
  const Result decoded = read_ours({url}, frames, 1);
  const Result fast_full = read_ours({url}, frames, 1, 60, true);
  const Result half = read_ours({url}, frames, 2);
  const Result vc = read_videocapture(url, frames);
  kill_child(fast);

  std::printf("\n%-44s %10s %14s %16s\n", "reader (same stream, same run)", "frames/s", "CPU ms/frame",
              "vs VideoCapture");
  auto row = [&](const char* name, const Result& r) {
    std::printf("%-44s %10.1f %14.3f %15.2fx\n", name, r.fps, r.cpu_ms, vc.cpu_ms > 0 ? r.cpu_ms / vc.cpu_ms : 0.0);
  };
  row("ours: curl+parser, passthrough (compressed)", pass);
  row("ours: curl+parser+TurboJPEG bgr8 (image_raw)", decoded);
  row("ours: ... bgr8, fast IDCT+upsample (fast_decode)", fast_full);
  row("ours: curl+parser+TurboJPEG 1/2 scale", half);
  row("cv::VideoCapture CAP_FFMPEG (bgr8)", vc);

  // Where the decoded path's floor is: each decoder alone on the same frame from memory (no
  // socket, no parser, output buffers reused), interleaved, median thread CPU per call. A full-size
  // bgr8 path costs at least its decode, whatever its I/O does.
  {
    JpegDecoder turbo;
    DecodeOptions exact, fast_options;
    fast_options.fast_dct = fast_options.fast_upsample = true;
    cv::Mat turbo_image, ffmpeg_image;
    std::vector<std::function<void()>> decoders = {
        [&] { turbo.decode_into(frame.data(), frame.size(), turbo_image, exact); },
        [&] { turbo.decode_into(frame.data(), frame.size(), turbo_image, fast_options); }};
#ifdef MCL_HAVE_LIBAV
    FfmpegBgrDecoder ffmpeg;
    std::vector<uint8_t> padded(frame);
    padded.resize(frame.size() + AV_INPUT_BUFFER_PADDING_SIZE, 0);
    bool ffmpeg_ok = true;
    decoders.push_back([&] { ffmpeg_ok = ffmpeg.decode(padded.data(), frame.size(), ffmpeg_image) && ffmpeg_ok; });
#endif
    for (auto& d : decoders) d();  // first calls allocate
    const std::vector<double> t = bench::race(decoders, static_cast<int>(std::max(50L, frames)));
    std::printf("\n%-44s %10s %14s %16s\n", "decode alone, from memory (no I/O)", "", "CPU ms/frame",
                "vs VideoCapture");
    auto decode_row = [&](const char* name, double ms) {
      std::printf("%-44s %10s %14.3f %15.2fx\n", name, "", ms, vc.cpu_ms > 0 ? ms / vc.cpu_ms : 0.0);
    };
    decode_row("TurboJPEG bgr8 (the node's default)", t[0]);
    decode_row("TurboJPEG bgr8 fast_decode", t[1]);
#ifdef MCL_HAVE_LIBAV
    if (ffmpeg_ok) {
      decode_row("FFmpeg mjpeg + swscale bgr24 (1 thread)", t[2]);
      std::printf("%-44s %10s %14s %15.2fx\n", "TurboJPEG default vs FFmpeg decode alone", "", "", t[0] / t[2]);
    } else {
      std::printf("FFmpeg's MJPEG decoder is not available in this libavcodec\n");
    }
#endif
  }

  // Latency at the cameras' real rate.
  Child paced = spawn_servers(frame, 1, 30.0);
  const Result lat = read_ours({url_of(paced.ports[0])}, 150, 1);
  kill_child(paced);
  std::printf("\nlatency server publish -> frame delivered (decoded), 30 fps, %zu frames: p50 %.2f ms, p95 %.2f ms\n",
              lat.latency_ms.size(), percentile(lat.latency_ms, 50), percentile(lat.latency_ms, 95));

  // Four cameras at 30 fps, decoded, for 10 s.
  Child four = spawn_servers(frame, 4, 30.0);
  std::vector<std::string> urls;
  for (int p : four.ports) urls.push_back(url_of(p));
  const Result quad = read_ours(urls, 300, 1, 30);
  kill_child(four);
  std::printf(
      "4 cameras x 30 fps decoded: %ld/%d frames in the window, %.1f frames/s total (%.1f per camera), "
      "%.2f CPU ms/frame = %.0f%% of one core; latency p50 %.2f ms, p95 %.2f ms\n",
      quad.frames, 4 * 300, quad.fps, quad.fps / 4, quad.cpu_ms, quad.cpu_ms * quad.fps / 10.0,
      percentile(quad.latency_ms, 50), percentile(quad.latency_ms, 95));
  return 0;
}
