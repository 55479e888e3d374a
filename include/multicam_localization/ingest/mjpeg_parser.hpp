// Incremental multipart/x-mixed-replace parser: bytes in (any chunking, down to one byte at a
// time), complete frames out with their part headers. Pure (no I/O), bounded memory, and tolerant
// of what real cameras send: boundaries declared with or without the leading "--", quoted
// boundaries, CRLF or bare LF, parts with or without Content-Length, a wrong Content-Length,
// missing/extra blank lines and garbage between parts. A part is delivered only when it is complete:
// SOI first, EOI last, and as long as its Content-Length says (a length that also covers the CRLF
// before the next delimiter is accepted). Anything else (oversize, malformed, truncated, a length
// that disagrees) is dropped and counted by cause; the stream goes on. Fuzzed by
// fuzz/fuzz_mjpeg_parser.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mcl::ingest {

struct MjpegFrame {
  std::vector<uint8_t> data;             // the part's body (the JPEG), bytes unchanged
  std::string content_type;              // "" when the part had none
  std::optional<size_t> content_length;  // as announced by the part (may have been wrong)
  // X-Timestamp (wall clock, s) and X-Timestamp-Monotonic (s), as mjpg-streamer/ustreamer send.
  std::optional<double> timestamp_s;
  std::optional<double> timestamp_monotonic_s;
  std::vector<std::pair<std::string, std::string>> headers;  // every part header, in order
};

struct MjpegParserOptions {
  size_t max_frame_bytes = 8u << 20;    // the upper bound on bytes per part: larger ones are skipped (oversize_parts)
  size_t max_header_bytes = 16u << 10;  // a part whose headers run longer is malformed
  // Drop parts whose body does not start with the JPEG SOI marker (malformed_parts) or does not end
  // with the EOI marker (missing_eoi_parts).
  bool require_jpeg = true;
};

struct MjpegParserStats {
  uint64_t bytes_in = 0;
  uint64_t frames = 0;
  uint64_t oversize_parts = 0;
  uint64_t malformed_parts = 0;            // bad/endless headers, empty or non-JPEG bodies
  uint64_t content_length_mismatches = 0;  // body length and Content-Length disagree: dropped (truncated or padded)
  uint64_t missing_eoi_parts = 0;          // body does not end with EOI (a truncated JPEG): dropped
  uint64_t garbage_bytes = 0;              // non-whitespace bytes outside any part
  uint64_t delimiters = 0;                 // boundary delimiters seen (0: the stream has no frame boundary)

  /// Parts dropped for any cause: oversize + malformed + Content-Length mismatches + missing EOI.
  uint64_t dropped_parts() const {
    return oversize_parts + malformed_parts + content_length_mismatches + missing_eoi_parts;
  }
  MjpegParserStats& operator+=(const MjpegParserStats& other);
};

class MjpegParser {
 public:
  using FrameCallback = std::function<void(MjpegFrame&&)>;

  // `boundary` as declared in the response's Content-Type (quotes and a leading "--" allowed);
  // empty: learn it from the first line that starts with "--".
  explicit MjpegParser(std::string boundary = "", MjpegParserOptions options = {});

  // The boundary parameter of a Content-Type header value, unquoted ("" if absent).
  // Throws std::invalid_argument when the type is not multipart/*.
  static std::string boundary_from_content_type(const std::string& content_type);

  /// Appends a chunk of the stream and delivers every part it completes, to on_frame or in the returned vector.
  void feed(const uint8_t* data, size_t size, const FrameCallback& on_frame);
  std::vector<MjpegFrame> feed(const uint8_t* data, size_t size);

  // Forget any partial part (after a reconnect); statistics are kept.
  void reset();

  /// Counts since construction (reset() keeps them).
  const MjpegParserStats& stats() const { return stats_; }
  // The delimiter searched for ("--" + boundary without its own leading "--"); "" until learnt.
  const std::string& delimiter() const { return delimiter_; }
  size_t buffered_bytes() const { return buffer_.size() - pos_; }

 private:
  enum class State { kSeekBoundary, kBoundaryLine, kHeaders, kBody, kLearnBoundary };
  /// Steps the state machine until it needs more bytes, delivering completed parts to on_frame.
  void run(const FrameCallback& on_frame);
  /// One step in the state named (seek a delimiter, learn the boundary, delimiter line, headers, body):
  /// true when it moved on, false when it needs more bytes.
  bool step_seek();
  bool step_learn();
  bool step_boundary_line();
  bool step_headers();
  bool step_body(const FrameCallback& on_frame);
  /// After a part's headers (pos_ at its body): drops a part announced above max_frame_bytes, else enters kBody.
  void begin_body();
  /// Index in buffer_ of the first delimiter at or after from; npos (size_t(-1)) when there is none.
  size_t find_delimiter(size_t from) const;
  /// Moves pos_ to new_pos; with count_garbage, counts the skipped non-whitespace bytes as garbage (unless
  /// discarding an oversize part).
  void skip_to(size_t new_pos, bool count_garbage);
  /// Delivers buffer_[begin, end) as part_'s body when it passes the checks, else counts the drop by cause.
  /// trim_whitespace: strip leading CR/LF and the trailing whitespace and dashes before a delimiter.
  void finish_part(size_t begin, size_t end, bool trim_whitespace, const FrameCallback& on_frame);
  /// Erases the consumed bytes once they are half the buffer or 1 MiB, shifting the offsets.
  void compact();

  std::string delimiter_;
  MjpegParserOptions options_;
  MjpegParserStats stats_;
  State state_;
  std::vector<uint8_t> buffer_;
  size_t pos_ = 0;         // first unconsumed byte
  size_t body_begin_ = 0;  // start of the current part's body
  size_t scan_ = 0;        // where the next delimiter search resumes
  size_t header_bytes_ = 0;
  bool discarding_ = false;    // skipping an oversize part: its bytes are not garbage
  bool in_long_line_ = false;  // learning the boundary inside a line longer than a delimiter line
  MjpegFrame part_;
};

}  // namespace mcl::ingest
