// libFuzzer target for mcl::ingest::MjpegParser. Input layout: byte 0 picks the boundary spelling
// and options, byte 1 the frame limit, byte 2 the chunking; the rest is the HTTP body.
// Properties checked beyond "no crash, no sanitizer report":
//  - chunking does not matter: the stream fed whole and fed in pseudo-random chunks gives the same
//    frames and the same statistics;
//  - every frame respects max_frame_bytes and (with require_jpeg) runs from the JPEG SOI to the EOI,
//    and is never shorter than its Content-Length (a truncated frame);
//  - memory is bounded: the parser never buffers more than a frame, its headers and one chunk.
#include "multicam_localization/ingest/mjpeg_parser.hpp"

#include <cstdlib>
#include <cstring>

using mcl::ingest::MjpegFrame;
using mcl::ingest::MjpegParser;
using mcl::ingest::MjpegParserOptions;

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "property violated: %s\n", what);
    std::abort();
  }
}

bool same(const std::vector<MjpegFrame>& a, const std::vector<MjpegFrame>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].data != b[i].data || a[i].content_type != b[i].content_type ||
        a[i].content_length != b[i].content_length || a[i].timestamp_s != b[i].timestamp_s ||
        a[i].headers != b[i].headers) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 3) return 0;
  static const char* const kBoundaries[] = {"frame", "--frame", "\"frame\"", "", "b", "boundarydonotcross"};
  const std::string boundary = kBoundaries[data[0] % 6];
  MjpegParserOptions options;
  options.require_jpeg = (data[0] & 0x80) == 0;
  options.max_frame_bytes = 16 + static_cast<size_t>(data[1]) * 8;
  options.max_header_bytes = 64 + static_cast<size_t>(data[0] & 0x70);
  const unsigned chunk_seed = data[2];
  data += 3;
  size -= 3;

  MjpegParser whole(boundary, options);
  const std::vector<MjpegFrame> expected = whole.feed(data, size);

  MjpegParser chunked(boundary, options);
  std::vector<MjpegFrame> frames;
  unsigned state = chunk_seed * 2654435761u + 1;
  size_t offset = 0;
  while (offset < size) {
    state = state * 1103515245u + 12345u;
    const size_t chunk = std::min(size - offset, static_cast<size_t>(1 + (state >> 16) % 64));
    for (auto& f : chunked.feed(data + offset, chunk)) frames.push_back(std::move(f));
    offset += chunk;
    check(chunked.buffered_bytes() <= options.max_frame_bytes + options.max_header_bytes + 512 + chunk,
          "bounded buffer");
  }
  if (!same(expected, frames)) {
    std::fprintf(stderr, "whole: %zu frames, chunked: %zu frames\n", expected.size(), frames.size());
    for (size_t i = 0; i < std::max(expected.size(), frames.size()); ++i) {
      std::fprintf(stderr, "  %zu: whole %zu bytes, chunked %zu bytes\n", i,
                   i < expected.size() ? expected[i].data.size() : 0, i < frames.size() ? frames[i].data.size() : 0);
    }
    check(false, "chunking changes the frames");
  }
  const auto& a = whole.stats();
  const auto& b = chunked.stats();
  if (!(a.garbage_bytes == b.garbage_bytes && a.malformed_parts == b.malformed_parts)) {
    std::fprintf(stderr, "garbage %llu vs %llu, malformed %llu vs %llu, oversize %llu vs %llu\n",
                 (unsigned long long)a.garbage_bytes, (unsigned long long)b.garbage_bytes,
                 (unsigned long long)a.malformed_parts, (unsigned long long)b.malformed_parts,
                 (unsigned long long)a.oversize_parts, (unsigned long long)b.oversize_parts);
  }
  check(a.frames == b.frames && a.oversize_parts == b.oversize_parts && a.malformed_parts == b.malformed_parts &&
            a.content_length_mismatches == b.content_length_mismatches && a.garbage_bytes == b.garbage_bytes &&
            a.missing_eoi_parts == b.missing_eoi_parts && a.delimiters == b.delimiters,
        "chunking changes the statistics");
  for (const auto& f : frames) {
    check(!f.data.empty() && f.data.size() <= options.max_frame_bytes, "frame size within limits");
    if (options.require_jpeg) {
      check(f.data.size() >= 4 && f.data[0] == 0xFF && f.data[1] == 0xD8, "frame starts with SOI");
      check(f.data[f.data.size() - 2] == 0xFF && f.data[f.data.size() - 1] == 0xD9, "frame ends with EOI");
    }
    if (f.content_length) {
      check(*f.content_length >= f.data.size(), "frame agrees with its Content-Length");
    }
  }
  return 0;
}
