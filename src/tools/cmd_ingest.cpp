// mcloc ingest: read an MJPEG stream (or poll a snapshot URL) without ROS and report what arrived:
// frames, fps, CPU per frame, malformed/skipped parts, reconnects, server->receipt latency.
#include "command.hpp"

#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/stream_client.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <ctime>
#include <mutex>

namespace {

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

mcl::ingest::StreamClientOptions client_options(const mcl::tools::ParsedArgs& args) {
  mcl::ingest::StreamClientOptions options;
  options.url = args.require("url");
  options.username = args.get("username");
  options.password = args.get("password");
  options.connect_timeout_s = args.get_double("connect-timeout-s", 3.0);
  options.stall_timeout_s = args.get_double("stall-timeout-s", 2.0);
  options.force_snapshot = args.flag("snapshot");
  options.snapshot_rate_hz = args.get_double("snapshot-rate-hz", 10.0);
  options.parser.max_frame_bytes = static_cast<size_t>(args.get_int("max-frame-bytes", 8 << 20));
  return options;
}

// What the stream delivered, counted from the client's thread (under `mutex`) until `wanted` frames.
struct IngestTally {
  long wanted = 0;
  bool decode = false;
  mcl::ingest::DecodeOptions decode_options;
  std::mutex mutex;
  std::condition_variable changed;
  long frames = 0, decode_failures = 0;
  uint64_t bytes = 0;
  int width = 0, height = 0;
  double cpu_start = 0, time_start = 0, time_end = 0, cpu_end = 0;
  std::vector<double> latency_ms;
  mcl::ingest::JpegDecoder decoder;
  cv::Mat image;
  std::vector<std::string> errors;

  void on_frame(const mcl::ingest::MjpegFrame& frame, const mcl::ingest::FrameTiming& timing) {
    std::lock_guard<std::mutex> lock(mutex);
    if (frames >= wanted) return;
    if (frames == 0) {  // measure from the first frame: connection set-up is not per-frame cost
      cpu_start = process_cpu_s();
      time_start = timing.receipt_steady_s;
    } else {
      bytes += frame.data.size();
      if (frame.timestamp_s) latency_ms.push_back((timing.receipt_wall_s - *frame.timestamp_s) * 1000.0);
    }
    if (decode) {
      try {
        decoder.decode_into(frame.data.data(), frame.data.size(), image, decode_options);
        width = image.cols;
        height = image.rows;
      } catch (const mcl::ingest::JpegError&) {
        ++decode_failures;
      }
    }
    if (++frames == wanted) {
      cpu_end = process_cpu_s();
      time_end = timing.receipt_steady_s;
      changed.notify_all();
    }
  }
  void on_message(const std::string& message, bool is_error) {
    std::lock_guard<std::mutex> lock(mutex);
    if (is_error && errors.size() < 20) errors.push_back(message);
  }
  // The summary; call with `mutex` held.
  nlohmann::json result(const std::string& url, const mcl::ingest::StreamClientStats& stats) const {
    const bool complete = frames >= wanted;
    const long measured = std::max(0L, frames - 1);  // intervals after the first frame
    const double elapsed = complete ? time_end - time_start : 0;
    nlohmann::json r = {
        {"url", mcl::ingest::MjpegStreamClient::redact_url(url)},
        {"frames", frames},
        {"complete", complete},
        {"fps", complete && elapsed > 0 ? measured / elapsed : 0.0},
        {"cpu_ms_per_frame", complete && measured > 0 ? (cpu_end - cpu_start) * 1000.0 / measured : 0.0},
        {"mean_frame_bytes", measured > 0 ? static_cast<double>(bytes) / measured : 0.0},
        {"decode", decode},
        {"malformed_parts", stats.parser.malformed_parts},
        {"oversize_parts", stats.parser.oversize_parts},
        {"content_length_mismatches", stats.parser.content_length_mismatches},
        {"missing_eoi_parts", stats.parser.missing_eoi_parts},
        {"no_frame_timeouts", stats.no_frame_timeouts},
        {"garbage_bytes", stats.parser.garbage_bytes},
        {"reconnects", stats.reconnects},
        {"stalls", stats.stalls},
        {"last_http_status", stats.last_http_status},
        {"errors", errors},
    };
    if (decode) {
      r["decode_failures"] = decode_failures;
      r["width"] = width;
      r["height"] = height;
    }
    if (!latency_ms.empty()) {
      // Only meaningful when the server's clock is this machine's (loopback, or synced with PTP/chrony).
      r["server_to_receipt_ms_p50"] = percentile(latency_ms, 50);
      r["server_to_receipt_ms_p95"] = percentile(latency_ms, 95);
    }
    return r;
  }
};

int run_ingest(const mcl::tools::ParsedArgs& args) {
  using namespace mcl::ingest;
  const StreamClientOptions options = client_options(args);
  IngestTally tally;
  tally.wanted = args.get_int("frames", 100);
  const double timeout_s = args.get_double("timeout-s", 20.0);
  tally.decode = args.flag("decode");
  tally.decode_options.scale_denominator = static_cast<int>(args.get_int("scale", 1));
  if (args.flag("gray")) tally.decode_options.format = PixelFormat::kMono8;
  if (tally.wanted <= 0) throw mcl::tools::UsageError("--frames must be > 0");
  JpegDecoder::scaled_size(1, 1, tally.decode_options.scale_denominator);  // validates --scale

  MjpegStreamClient client(
      options, [&](MjpegFrame&& frame, const FrameTiming& timing) { tally.on_frame(frame, timing); },
      [&](const std::string& message, bool is_error) { tally.on_message(message, is_error); });
  client.start();
  {
    std::unique_lock<std::mutex> lock(tally.mutex);
    tally.changed.wait_for(lock, std::chrono::duration<double>(timeout_s),
                           [&] { return tally.frames >= tally.wanted; });
  }
  client.stop();
  const auto stats = client.stats();
  std::lock_guard<std::mutex> lock(tally.mutex);
  mcl::tools::emit(args, tally.result(options.url, stats));
  return tally.frames >= tally.wanted ? 0 : 1;
}

MCLOC_COMMAND({"ingest",
               "read an MJPEG stream without ROS: frames, fps, CPU per frame, dropped parts, reconnects",
               "--url URL [--frames N] [--decode [--scale 1|2|4|8] [--gray]] [--timeout-s S] [--json]",
               {{"url", "URL", "http://[user:pass@]host:port/path of the MJPEG stream or snapshot"},
                {"frames", "N", "frames to read (default 100); exit 1 if fewer arrive before --timeout-s"},
                {"decode", "", "decode every frame (TurboJPEG) as the node does for image_raw"},
                {"scale", "D", "with --decode: decode at 1/D size (1, 2, 4, 8)"},
                {"gray", "", "with --decode: decode straight to grayscale"},
                {"snapshot", "", "the URL serves single JPEGs: poll it"},
                {"snapshot-rate-hz", "HZ", "snapshot polling rate (default 10)"},
                {"timeout-s", "S", "give up after S seconds (default 20)"},
                {"connect-timeout-s", "S", "TCP connect timeout (default 3)"},
                {"stall-timeout-s", "S", "reconnect after S seconds without data (default 2)"},
                {"max-frame-bytes", "B", "skip larger parts (default 8 MiB)"},
                {"username", "USER", "HTTP basic/digest user (overrides the URL's)"},
                {"password", "PASS", "HTTP password (never printed)"}},
               run_ingest});

}  // namespace
