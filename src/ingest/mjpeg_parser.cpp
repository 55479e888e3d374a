#include "multicam_localization/ingest/mjpeg_parser.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace mcl::ingest {

namespace {

constexpr size_t npos = static_cast<size_t>(-1);
constexpr size_t kMaxBoundaryLine = 256;  // bytes after a delimiter before its line must end

bool is_space(uint8_t c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && is_space(static_cast<uint8_t>(s[b]))) ++b;
  while (e > b && is_space(static_cast<uint8_t>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string unquote(const std::string& value) {
  if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
    std::string out;
    for (size_t i = 1; i + 1 < value.size(); ++i) {
      if (value[i] == '\\' && i + 2 < value.size()) ++i;
      out += value[i];
    }
    return out;
  }
  return value;
}

std::optional<size_t> parse_size(const std::string& text) {
  if (text.empty() || text.size() > 15) return std::nullopt;
  size_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    value = value * 10 + static_cast<size_t>(c - '0');
  }
  return value;
}

std::optional<double> parse_seconds(const std::string& text) {
  if (text.empty() || text.size() > 64) return std::nullopt;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(value) || value < 0) return std::nullopt;
  return value;
}

// A "Name: value" header line into the part (the fields the parser reads, and the list of all);
// a line without a colon is not a header and is ignored.
void record_header(const std::string& line, MjpegFrame& part) {
  const size_t colon = line.find(':');
  if (colon == std::string::npos) return;
  const std::string name = trim(line.substr(0, colon));
  const std::string value = trim(line.substr(colon + 1));
  const std::string key = lower(name);
  if (key == "content-type") {
    part.content_type = value;
  } else if (key == "content-length") {
    part.content_length = parse_size(value);  // unparsable: treated as absent
  } else if (key == "x-timestamp") {
    part.timestamp_s = parse_seconds(value);
  } else if (key == "x-timestamp-monotonic") {
    part.timestamp_monotonic_s = parse_seconds(value);
  }
  part.headers.emplace_back(name, value);
}

}  // namespace

MjpegParserStats& MjpegParserStats::operator+=(const MjpegParserStats& other) {
  bytes_in += other.bytes_in;
  frames += other.frames;
  oversize_parts += other.oversize_parts;
  malformed_parts += other.malformed_parts;
  content_length_mismatches += other.content_length_mismatches;
  missing_eoi_parts += other.missing_eoi_parts;
  garbage_bytes += other.garbage_bytes;
  delimiters += other.delimiters;
  return *this;
}

MjpegParser::MjpegParser(std::string boundary, MjpegParserOptions options) : options_(options) {
  std::string b = unquote(trim(boundary));
  // Servers disagree on whether the declared boundary includes the "--" that precedes it in the
  // body; searching for "--" + (boundary without a leading "--") matches both spellings.
  if (b.rfind("--", 0) == 0) b = b.substr(2);
  if (b.size() > 200) throw std::invalid_argument("multipart boundary longer than 200 characters");
  delimiter_ = b.empty() ? "" : "--" + b;
  state_ = delimiter_.empty() ? State::kLearnBoundary : State::kSeekBoundary;
}

std::string MjpegParser::boundary_from_content_type(const std::string& content_type) {
  const std::string lowered = lower(content_type);
  if (trim(lowered).rfind("multipart/", 0) != 0) {
    throw std::invalid_argument("Content-Type '" + content_type + "' is not multipart/*: not an MJPEG stream");
  }
  size_t i = 0;
  while ((i = lowered.find(';', i)) != std::string::npos) {
    ++i;
    const size_t end = content_type.find(';', i);
    const std::string param = trim(content_type.substr(i, end == std::string::npos ? std::string::npos : end - i));
    const size_t eq = param.find('=');
    if (eq != std::string::npos && lower(trim(param.substr(0, eq))) == "boundary") {
      return unquote(trim(param.substr(eq + 1)));
    }
  }
  return "";
}

std::vector<MjpegFrame> MjpegParser::feed(const uint8_t* data, size_t size) {
  std::vector<MjpegFrame> frames;
  feed(data, size, [&frames](MjpegFrame&& frame) { frames.push_back(std::move(frame)); });
  return frames;
}

void MjpegParser::feed(const uint8_t* data, size_t size, const FrameCallback& on_frame) {
  if (size == 0) return;
  stats_.bytes_in += size;
  buffer_.insert(buffer_.end(), data, data + size);
  run(on_frame);
  compact();
}

void MjpegParser::reset() {
  buffer_.clear();
  pos_ = body_begin_ = scan_ = header_bytes_ = 0;
  discarding_ = in_long_line_ = false;
  part_ = MjpegFrame{};
  state_ = delimiter_.empty() ? State::kLearnBoundary : State::kSeekBoundary;
}

void MjpegParser::run(const FrameCallback& on_frame) {
  for (;;) {
    bool progressed = false;
    switch (state_) {
      case State::kLearnBoundary:
        progressed = step_learn();
        break;
      case State::kSeekBoundary:
        progressed = step_seek();
        break;
      case State::kBoundaryLine:
        progressed = step_boundary_line();
        break;
      case State::kHeaders:
        progressed = step_headers();
        break;
      case State::kBody:
        progressed = step_body(on_frame);
        break;
    }
    if (!progressed) return;
  }
}

size_t MjpegParser::find_delimiter(size_t from) const {
  if (from >= buffer_.size() || buffer_.size() - from < delimiter_.size()) return npos;
  const void* hit = memmem(buffer_.data() + from, buffer_.size() - from, delimiter_.data(), delimiter_.size());
  return hit ? static_cast<size_t>(static_cast<const uint8_t*>(hit) - buffer_.data()) : npos;
}

void MjpegParser::skip_to(size_t new_pos, bool count_garbage) {
  if (count_garbage && !discarding_) {
    for (size_t i = pos_; i < new_pos; ++i) stats_.garbage_bytes += is_space(buffer_[i]) ? 0 : 1;
  }
  pos_ = new_pos;
}

bool MjpegParser::step_learn() {
  // The first line that starts with "--" names the boundary.
  for (;;) {
    const auto begin = buffer_.begin() + static_cast<std::ptrdiff_t>(pos_);
    const auto nl = std::find(begin, buffer_.end(), '\n');
    if (nl == buffer_.end()) {
      // A long line cannot name the boundary: drop it up to its end (remembering we are inside it).
      if (in_long_line_ || buffer_.size() - pos_ > kMaxBoundaryLine) {
        skip_to(buffer_.size(), true);
        in_long_line_ = true;
      }
      return false;
    }
    const bool long_line = in_long_line_ || static_cast<size_t>(nl - begin) > kMaxBoundaryLine;
    in_long_line_ = false;
    const std::string line = trim(std::string(begin, nl));
    if (!long_line && line.size() > 2 && line.size() <= 202 && line.rfind("--", 0) == 0) {
      delimiter_ = line;
      state_ = State::kSeekBoundary;
      return true;
    }
    skip_to(static_cast<size_t>(nl - buffer_.begin()) + 1, true);
  }
}

bool MjpegParser::step_seek() {
  const size_t hit = find_delimiter(pos_);
  if (hit == npos) {
    // Keep the tail that could be the start of a delimiter split across chunks.
    const size_t keep = delimiter_.size() - 1;
    if (buffer_.size() > pos_ + keep) skip_to(buffer_.size() - keep, true);
    return false;
  }
  skip_to(hit, true);
  discarding_ = false;
  pos_ = hit + delimiter_.size();
  state_ = State::kBoundaryLine;
  return true;
}

bool MjpegParser::step_boundary_line() {
  // Look for the end of the delimiter line within kMaxBoundaryLine bytes only, so the outcome does
  // not depend on how the stream was chunked.
  const auto begin = buffer_.begin() + static_cast<std::ptrdiff_t>(pos_);
  const auto limit = begin + static_cast<std::ptrdiff_t>(std::min(buffer_.size() - pos_, kMaxBoundaryLine));
  const auto found = std::find(begin, limit, '\n');
  if (found == limit) {
    if (buffer_.size() - pos_ < kMaxBoundaryLine) return false;  // wait for the rest of the line
    state_ = State::kSeekBoundary;                               // no line end: not a real delimiter
    return true;
  }
  const auto nl = found;
  const std::string rest = trim(std::string(begin, nl));
  if (rest.rfind("--", 0) == 0) {  // close delimiter: the multipart body ended; look for more
    pos_ = static_cast<size_t>(nl - buffer_.begin()) + 1;
    state_ = State::kSeekBoundary;
    return true;
  }
  if (!rest.empty()) {  // the delimiter was the prefix of something else ("--frameXYZ")
    state_ = State::kSeekBoundary;
    return true;
  }
  ++stats_.delimiters;
  pos_ = static_cast<size_t>(nl - buffer_.begin()) + 1;
  part_ = MjpegFrame{};
  header_bytes_ = 0;
  state_ = State::kHeaders;
  return true;
}

bool MjpegParser::step_headers() {
  for (;;) {
    const size_t avail = buffer_.size() - pos_;
    if (avail == 0) return false;
    // A part that forgot the blank line after its headers: the JPEG SOI starts the body.
    if (options_.require_jpeg && buffer_[pos_] == 0xFF) {
      if (avail < 2) return false;
      if (buffer_[pos_ + 1] == 0xD8) break;
    }
    const auto begin = buffer_.begin() + static_cast<std::ptrdiff_t>(pos_);
    const auto nl = std::find(begin, buffer_.end(), '\n');
    if (nl == buffer_.end()) {
      if (header_bytes_ + avail > options_.max_header_bytes) {
        ++stats_.malformed_parts;
        state_ = State::kSeekBoundary;
        return true;
      }
      return false;
    }
    const size_t line_size = static_cast<size_t>(nl - begin);
    header_bytes_ += line_size + 1;
    if (header_bytes_ > options_.max_header_bytes) {
      ++stats_.malformed_parts;
      state_ = State::kSeekBoundary;
      return true;
    }
    const size_t line_start = pos_;
    std::string line(begin, nl);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos_ = line_start + line_size + 1;
    if (line.empty()) {
      // Extra blank line(s) before any header: skip them (the SOI check above starts the body).
      if (part_.headers.empty() && options_.require_jpeg) continue;
      break;
    }
    if (line.compare(0, delimiter_.size(), delimiter_) == 0) {  // a part without a body
      ++stats_.malformed_parts;
      pos_ = line_start + delimiter_.size();
      state_ = State::kBoundaryLine;
      return true;
    }
    record_header(line, part_);
  }
  begin_body();
  return true;
}

void MjpegParser::begin_body() {
  // Body starts at pos_.
  if (part_.content_length && *part_.content_length > options_.max_frame_bytes) {
    ++stats_.oversize_parts;
    discarding_ = true;
    state_ = State::kSeekBoundary;
    return;
  }
  body_begin_ = scan_ = pos_;
  state_ = State::kBody;
}

bool MjpegParser::step_body(const FrameCallback& on_frame) {
  const size_t hit = find_delimiter(scan_);
  // A body may run this far past max_frame_bytes before its delimiter (trailing CRLF and dashes);
  // the raw span, not the trimmed one, decides, so that the early drop below agrees with this.
  const size_t max_span = options_.max_frame_bytes + delimiter_.size() + 4;
  auto finish_at_delimiter = [&] {
    if (hit - body_begin_ > max_span) {
      ++stats_.oversize_parts;
    } else {
      finish_part(body_begin_, hit, true, on_frame);
    }
    pos_ = hit;
    state_ = State::kSeekBoundary;
    return true;
  };
  if (part_.content_length) {
    const size_t length_end = body_begin_ + *part_.content_length;
    // A delimiter wholly inside the announced length: the Content-Length was too large. ("Wholly":
    // one straddling the end cannot be seen yet when the body's last byte arrives, and the result
    // must not depend on how the stream was chunked.)
    if (hit != npos && hit + delimiter_.size() <= length_end) return finish_at_delimiter();
    if (buffer_.size() >= length_end) {
      const bool complete_jpeg = *part_.content_length >= 4 && buffer_[body_begin_] == 0xFF &&
                                 buffer_[body_begin_ + 1] == 0xD8 && buffer_[length_end - 2] == 0xFF &&
                                 buffer_[length_end - 1] == 0xD9;
      if (complete_jpeg || !options_.require_jpeg) {
        // The fast path: the frame is out as soon as its last byte arrives, no wait for the next boundary.
        finish_part(body_begin_, length_end, false, on_frame);
        pos_ = length_end;
        state_ = State::kSeekBoundary;
        return true;
      }
      // Does not end where announced (Content-Length too small, or trailing bytes): trust the boundary.
      if (hit != npos) return finish_at_delimiter();
    }
  } else if (hit != npos) {
    return finish_at_delimiter();
  }
  // Drop early only once a delimiter starting within max_span would already be complete.
  if (buffer_.size() - body_begin_ >= max_span + delimiter_.size()) {
    ++stats_.oversize_parts;
    discarding_ = true;
    state_ = State::kSeekBoundary;
    pos_ = buffer_.size() - (delimiter_.size() - 1);
    return true;
  }
  const size_t keep = delimiter_.size() - 1;
  scan_ = std::max(body_begin_, buffer_.size() > keep ? buffer_.size() - keep : 0);
  return false;
}

void MjpegParser::finish_part(size_t begin, size_t end, bool trim_whitespace, const FrameCallback& on_frame) {
  const size_t raw_size = end - begin;  // up to the delimiter: what a length counting the CRLF covers
  if (trim_whitespace) {
    // "----frame" when "--frame" was declared: the extra dashes belong to the delimiter line.
    while (end > begin && buffer_[end - 1] == '-') --end;
    while (end > begin && is_space(buffer_[end - 1])) --end;
    while (begin < end && (buffer_[begin] == '\r' || buffer_[begin] == '\n')) ++begin;
  }
  const size_t size = end - begin;
  if (size == 0) {
    ++stats_.malformed_parts;
    return;
  }
  if (size > options_.max_frame_bytes) {
    ++stats_.oversize_parts;
    return;
  }
  if (options_.require_jpeg && (size < 2 || buffer_[begin] != 0xFF || buffer_[begin + 1] != 0xD8)) {
    ++stats_.malformed_parts;
    return;
  }
  // A length that disagrees means bytes were lost or added: the body cannot be trusted, even when
  // it happens to decode (a truncated JPEG decodes with a grey bottom).
  if (part_.content_length && (*part_.content_length < size || *part_.content_length > raw_size)) {
    ++stats_.content_length_mismatches;
    return;
  }
  if (options_.require_jpeg && (size < 4 || buffer_[end - 2] != 0xFF || buffer_[end - 1] != 0xD9)) {
    ++stats_.missing_eoi_parts;
    return;
  }
  part_.data.assign(buffer_.begin() + static_cast<std::ptrdiff_t>(begin),
                    buffer_.begin() + static_cast<std::ptrdiff_t>(end));
  ++stats_.frames;
  MjpegFrame frame = std::move(part_);
  part_ = MjpegFrame{};
  if (on_frame) on_frame(std::move(frame));
}

void MjpegParser::compact() {
  if (pos_ == 0) return;
  if (pos_ < buffer_.size() / 2 && pos_ < (1u << 20)) return;
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(pos_));
  body_begin_ = body_begin_ >= pos_ ? body_begin_ - pos_ : 0;
  scan_ = scan_ >= pos_ ? scan_ - pos_ : 0;
  pos_ = 0;
}

}  // namespace mcl::ingest
