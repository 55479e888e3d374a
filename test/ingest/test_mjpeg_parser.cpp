// MjpegParser against streams built byte by byte the way mjpg-streamer, ustreamer and sloppier
// cameras write them; every case is also fed split at every byte offset.
#include "multicam_localization/ingest/mjpeg_parser.hpp"

#include "fake_jpeg.hpp"

#include <gtest/gtest.h>

#include <random>

using mcl::ingest::MjpegFrame;
using mcl::ingest::MjpegParser;
using mcl::ingest::MjpegParserOptions;

namespace {

using Bytes = std::vector<uint8_t>;

// A JPEG-shaped payload (SOI ... EOI) whose body never contains '-' so it cannot fake a boundary.
Bytes fake_jpeg(size_t size, uint32_t seed) {
  std::mt19937 rng(seed);
  Bytes b(size);
  for (auto& c : b) {
    c = static_cast<uint8_t>(rng());
    if (c == '-') c = 'x';
  }
  ingest_test::mark_as_jpeg(b);
  return b;
}

struct PartStyle {
  std::string delimiter = "--frame";
  std::string eol = "\r\n";
  bool content_length = true;
  long length_error = 0;  // added to the announced Content-Length
  std::string stamp;      // X-Timestamp value, "" for none
  std::string after_body = "\r\n";
};

std::string part(const Bytes& jpeg, const PartStyle& s = {}) {
  std::string p = s.delimiter + s.eol + "Content-Type: image/jpeg" + s.eol;
  if (s.content_length) p += "Content-Length: " + std::to_string(long(jpeg.size()) + s.length_error) + s.eol;
  if (!s.stamp.empty()) p += "X-Timestamp: " + s.stamp + s.eol;
  p += s.eol;
  p.append(jpeg.begin(), jpeg.end());
  return p + s.after_body;
}

Bytes bytes(const std::string& s) { return Bytes(s.begin(), s.end()); }

std::vector<MjpegFrame> feed_all(MjpegParser& parser, const Bytes& stream) {
  return parser.feed(stream.data(), stream.size());
}

// Feeds `stream` split at every offset (two chunks) and one byte at a time; each must give `expected`.
void expect_same_at_every_split(const std::string& boundary, const Bytes& stream, const std::vector<Bytes>& expected,
                                MjpegParserOptions options = {}) {
  auto check = [&](const std::vector<MjpegFrame>& frames, const std::string& how) {
    ASSERT_EQ(frames.size(), expected.size()) << how;
    for (size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].data, expected[i]) << how << " frame " << i;
  };
  for (size_t split = 0; split <= stream.size(); ++split) {
    MjpegParser parser(boundary, options);
    auto frames = parser.feed(stream.data(), split);
    auto rest = parser.feed(stream.data() + split, stream.size() - split);
    frames.insert(frames.end(), std::make_move_iterator(rest.begin()), std::make_move_iterator(rest.end()));
    check(frames, "split at " + std::to_string(split));
  }
  MjpegParser parser(boundary, options);
  std::vector<MjpegFrame> frames;
  for (uint8_t byte : stream) {
    for (auto& f : parser.feed(&byte, 1)) frames.push_back(std::move(f));
  }
  check(frames, "byte by byte");
}

}  // namespace

TEST(MjpegParser, BoundaryFromContentType) {
  EXPECT_EQ(MjpegParser::boundary_from_content_type("multipart/x-mixed-replace;boundary=boundarydonotcross"),
            "boundarydonotcross");
  EXPECT_EQ(MjpegParser::boundary_from_content_type("Multipart/X-Mixed-Replace; charset=x; Boundary=\"my frame\""),
            "my frame");
  EXPECT_EQ(MjpegParser::boundary_from_content_type("multipart/x-mixed-replace; boundary=--myboundary"),
            "--myboundary");
  EXPECT_EQ(MjpegParser::boundary_from_content_type("multipart/x-mixed-replace"), "");
  EXPECT_THROW(MjpegParser::boundary_from_content_type("text/html; charset=utf-8"), std::invalid_argument);
}

TEST(MjpegParser, CleanStreamGivesFramesAndHeaders) {
  const Bytes a = fake_jpeg(500, 1), b = fake_jpeg(800, 2);
  PartStyle s;
  s.stamp = "1700000000.250000";
  std::string stream = part(a, s);
  s.stamp = "1700000000.350000";
  stream += part(b, s);
  MjpegParser parser("frame");
  const auto frames = feed_all(parser, bytes(stream));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].data, a);
  EXPECT_EQ(frames[1].data, b);
  EXPECT_EQ(frames[0].content_type, "image/jpeg");
  ASSERT_TRUE(frames[0].content_length);
  EXPECT_EQ(*frames[0].content_length, 500u);
  ASSERT_TRUE(frames[1].timestamp_s);
  EXPECT_DOUBLE_EQ(*frames[1].timestamp_s, 1700000000.35);
  EXPECT_FALSE(frames[0].timestamp_monotonic_s);
  EXPECT_EQ(frames[0].headers.size(), 3u);
  EXPECT_EQ(parser.stats().frames, 2u);
  EXPECT_EQ(parser.stats().malformed_parts + parser.stats().oversize_parts + parser.stats().garbage_bytes, 0u);
}

TEST(MjpegParser, FrameWithContentLengthIsOutWithoutWaitingForTheNextBoundary) {
  const Bytes a = fake_jpeg(300, 3);
  PartStyle s;
  s.after_body = "";
  MjpegParser parser("frame");
  EXPECT_EQ(feed_all(parser, bytes(part(a, s))).size(), 1u);
}

TEST(MjpegParser, EverySplitWithContentLengthCrlf) {
  const std::vector<Bytes> jpegs = {fake_jpeg(120, 4), fake_jpeg(90, 5), fake_jpeg(150, 6)};
  std::string stream;
  for (const auto& j : jpegs) stream += part(j);
  expect_same_at_every_split("frame", bytes(stream), jpegs);
}

TEST(MjpegParser, EverySplitWithoutContentLengthBareLf) {
  const std::vector<Bytes> jpegs = {fake_jpeg(120, 7), fake_jpeg(90, 8), fake_jpeg(150, 9)};
  PartStyle s;
  s.content_length = false;
  s.eol = "\n";
  s.after_body = "\n";
  std::string stream;
  for (const auto& j : jpegs) stream += part(j, s);
  stream += "--frame\n";  // without Content-Length a part ends at the next delimiter
  expect_same_at_every_split("frame", bytes(stream), jpegs);
}

TEST(MjpegParser, BoundarySpellings) {
  const Bytes a = fake_jpeg(200, 10), b = fake_jpeg(210, 11);
  struct Case {
    std::string declared, in_body;
  };
  const Case cases[] = {
      {"frame", "--frame"},            // RFC 2046
      {"--frame", "--frame"},          // declared with the dashes it is written with (common)
      {"--frame", "----frame"},        // declared with dashes, RFC-style in the body
      {"\"my frame\"", "--my frame"},  // quoted
      {"", "--learnt"},                // no boundary parameter: learnt from the first line
  };
  for (const auto& c : cases) {
    PartStyle s;
    s.delimiter = c.in_body;
    for (bool with_length : {true, false}) {
      s.content_length = with_length;
      const std::string stream = part(a, s) + part(b, s) + c.in_body + "--\r\n";
      expect_same_at_every_split(c.declared, bytes(stream), {a, b});
    }
  }
}

TEST(MjpegParser, MissingAndExtraLineBreaks) {
  const Bytes a = fake_jpeg(200, 12), b = fake_jpeg(220, 13);
  for (bool with_length : {true, false}) {
    PartStyle s;
    s.content_length = with_length;
    // No CRLF between the body and the next delimiter.
    PartStyle tight = s;
    tight.after_body = "";
    expect_same_at_every_split("frame", bytes(part(a, tight) + part(b, tight) + "--frame\r\n"), {a, b});
    // Extra CRLFs after the body and an extra blank line after the delimiter line.
    PartStyle loose = s;
    loose.after_body = "\r\n\r\n\r\n";
    std::string extra_blank = part(b, loose);
    extra_blank.insert(std::string("--frame\r\n").size(), "\r\n");
    expect_same_at_every_split("frame", bytes(part(a, loose) + extra_blank + "--frame\r\n"), {a, b});
    // The blank line after the headers forgotten: the JPEG SOI starts the body.
    std::string no_blank = part(a, s);
    const size_t blank = no_blank.find("\r\n\r\n");
    no_blank.erase(blank, 2);
    MjpegParser parser("frame");
    const auto frames = feed_all(parser, bytes(no_blank + part(b, s) + "--frame\r\n"));
    ASSERT_EQ(frames.size(), 2u) << "with_length " << with_length;
    EXPECT_EQ(frames[0].data, a);
    EXPECT_EQ(frames[1].data, b);
  }
}

TEST(MjpegParser, GarbageBetweenPartsIsSkippedAndCounted) {
  const Bytes a = fake_jpeg(200, 14), b = fake_jpeg(220, 15);
  const std::string garbage = "HTTP junk <html>nothing to see</html> \x01\x02\x03";
  size_t non_space = 0;
  for (char c : garbage) non_space += (c != ' ') ? 1 : 0;
  for (bool with_length : {true, false}) {
    PartStyle s;
    s.content_length = with_length;
    // Without Content-Length, bytes after a body are indistinguishable from the body's tail: there
    // garbage can only be recognised before the first part.
    const std::string stream = garbage + part(a, s) + (with_length ? garbage : "") + part(b, s) + "--frame\r\n";
    expect_same_at_every_split("frame", bytes(stream), {a, b});
    MjpegParser parser("frame");
    feed_all(parser, bytes(stream));
    EXPECT_EQ(parser.stats().garbage_bytes, (with_length ? 2 : 1) * non_space);
  }
}

TEST(MjpegParser, APartWhoseLengthDisagreesIsDroppedAndCounted) {
  const Bytes a = fake_jpeg(300, 16), b = fake_jpeg(310, 17), c = fake_jpeg(320, 18);
  // Announced longer (bytes were lost: a truncated frame) or shorter (bytes were added) than what
  // came before the next delimiter: the part cannot be trusted and goes nowhere; its neighbours do.
  for (long error : {-40L, -1L, +3L, +25L, +1000L}) {
    PartStyle wrong;
    wrong.length_error = error;
    const std::string stream = part(a) + part(b, wrong) + part(c) + "--frame\r\n";
    expect_same_at_every_split("frame", bytes(stream), {a, c});
    MjpegParser parser("frame");
    feed_all(parser, bytes(stream));
    EXPECT_EQ(parser.stats().content_length_mismatches, 1u) << "error " << error;
    EXPECT_EQ(parser.stats().dropped_parts(), 1u) << "error " << error;
    EXPECT_EQ(parser.stats().frames, 2u) << "error " << error;
  }
  // A length that also counts the CRLF before the delimiter covers only the line end, no image
  // byte: the frame is whole and delivered.
  for (long error : {+1L, +2L}) {
    PartStyle crlf;
    crlf.length_error = error;
    const std::string stream = part(a) + part(b, crlf) + part(c) + "--frame\r\n";
    expect_same_at_every_split("frame", bytes(stream), {a, b, c});
  }
  // An unparsable Content-Length is ignored (the boundary ends the part).
  std::string bad = part(a);
  bad.replace(bad.find("Content-Length: 300"), 19, "Content-Length: 3x0");
  MjpegParser parser("frame");
  const auto frames = feed_all(parser, bytes(bad + part(b)));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].data, a);
}

TEST(MjpegParser, ATruncatedFrameIsNeverDelivered) {
  // The server cut a frame short (a camera on Wi-Fi, a full send buffer): the part's Content-Length
  // is larger than what came before the next boundary. Without a length, only the missing EOI
  // tells.
  const Bytes a = fake_jpeg(400, 30), b = fake_jpeg(400, 31), c = fake_jpeg(400, 32);
  const Bytes half(b.begin(), b.begin() + 200);  // SOI, no EOI
  for (bool with_length : {true, false}) {
    PartStyle s;
    s.content_length = with_length;
    std::string cut = s.delimiter + "\r\nContent-Type: image/jpeg\r\n";
    if (with_length) cut += "Content-Length: " + std::to_string(b.size()) + "\r\n";
    cut += "\r\n" + std::string(half.begin(), half.end()) + "\r\n";
    const std::string stream = part(a, s) + cut + part(c, s) + "--frame\r\n";
    expect_same_at_every_split("frame", bytes(stream), {a, c});
    MjpegParser parser("frame");
    feed_all(parser, bytes(stream));
    EXPECT_EQ(parser.stats().frames, 2u);
    if (with_length) {
      EXPECT_EQ(parser.stats().content_length_mismatches, 1u);
    } else {
      EXPECT_EQ(parser.stats().missing_eoi_parts, 1u);
    }
    EXPECT_EQ(parser.stats().dropped_parts(), 1u);
  }
  // A length that matches the bytes but a body that does not end with EOI (the camera's encoder
  // stopped mid-frame and the server announced what it had).
  PartStyle honest;
  const std::string stream = part(a) + part(half, honest) + part(c) + "--frame\r\n";
  expect_same_at_every_split("frame", bytes(stream), {a, c});
  MjpegParser parser("frame");
  feed_all(parser, bytes(stream));
  EXPECT_EQ(parser.stats().missing_eoi_parts, 1u);
  EXPECT_EQ(parser.stats().content_length_mismatches, 0u);
}

TEST(MjpegParser, CountsDelimitersSoAStreamWithoutBoundariesIsRecognised) {
  MjpegParser parser("frame");
  const Bytes junk(100000, 'z');
  feed_all(parser, junk);
  EXPECT_EQ(parser.stats().delimiters, 0u);
  feed_all(parser, bytes(part(fake_jpeg(100, 33))));
  EXPECT_EQ(parser.stats().delimiters, 1u);
}

TEST(MjpegParser, OversizePartsAreSkippedAndTheStreamGoesOn) {
  MjpegParserOptions options;
  options.max_frame_bytes = 1000;
  const Bytes small1 = fake_jpeg(400, 19), big = fake_jpeg(5000, 20), small2 = fake_jpeg(500, 21);
  for (bool with_length : {true, false}) {
    PartStyle s;
    s.content_length = with_length;
    const std::string stream = part(small1, s) + part(big, s) + part(small2, s) + "--frame\r\n";
    MjpegParser parser("frame", options);
    const auto frames = feed_all(parser, bytes(stream));
    ASSERT_EQ(frames.size(), 2u) << "with_length " << with_length;
    EXPECT_EQ(frames[0].data, small1);
    EXPECT_EQ(frames[1].data, small2);
    EXPECT_EQ(parser.stats().oversize_parts, 1u);
    EXPECT_EQ(parser.stats().garbage_bytes, 0u);
    expect_same_at_every_split("frame", bytes(stream), {small1, small2}, options);
  }
}

TEST(MjpegParser, MalformedPartsAreSkippedAndCounted) {
  const Bytes a = fake_jpeg(200, 22), b = fake_jpeg(200, 23);
  // A text part (not a JPEG), a part with no body at all, then a good one.
  const std::string text = "--frame\r\nContent-Type: text/plain\r\nContent-Length: 5\r\n\r\nhello\r\n";
  const std::string empty = "--frame\r\nContent-Type: image/jpeg\r\n";
  MjpegParser parser("frame");
  const auto frames = feed_all(parser, bytes(part(a) + text + empty + part(b)));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].data, a);
  EXPECT_EQ(frames[1].data, b);
  EXPECT_EQ(parser.stats().malformed_parts, 2u);
  // Headers that never end.
  MjpegParserOptions options;
  options.max_header_bytes = 256;
  MjpegParser endless("frame", options);
  std::string stream = "--frame\r\n";
  for (int i = 0; i < 50; ++i) stream += "X-Filler: 0123456789\r\n";
  stream += part(a);
  const auto after = feed_all(endless, bytes(stream));
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].data, a);
  EXPECT_EQ(endless.stats().malformed_parts, 1u);
}

TEST(MjpegParser, TimestampHeadersAreParsedOnlyWhenSane) {
  const Bytes a = fake_jpeg(100, 24);
  std::string p = part(a);
  p.insert(p.find("\r\n\r\n") + 2, "X-Timestamp: nan\r\nX-Timestamp-Monotonic: 12345.678\r\n");
  MjpegParser parser("frame");
  const auto frames = feed_all(parser, bytes(p));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FALSE(frames[0].timestamp_s);
  ASSERT_TRUE(frames[0].timestamp_monotonic_s);
  EXPECT_DOUBLE_EQ(*frames[0].timestamp_monotonic_s, 12345.678);
}

TEST(MjpegParser, MemoryStaysBoundedOnEndlessGarbage) {
  MjpegParserOptions options;
  options.max_frame_bytes = 64 * 1024;
  MjpegParser parser("frame", options);
  Bytes junk(64 * 1024, 'z');
  for (int i = 0; i < 160; ++i) {  // 10 MiB
    parser.feed(junk.data(), junk.size());
    EXPECT_LE(parser.buffered_bytes(), 16u);
  }
  EXPECT_EQ(parser.stats().garbage_bytes, 160u * 64 * 1024 - parser.buffered_bytes());
  // A part without Content-Length that never ends is dropped at max_frame_bytes.
  const std::string head = "--frame\r\nContent-Type: image/jpeg\r\n\r\n\xFF\xD8";
  parser.feed(reinterpret_cast<const uint8_t*>(head.data()), head.size());
  for (int i = 0; i < 20; ++i) {
    parser.feed(junk.data(), junk.size());
    EXPECT_LE(parser.buffered_bytes(), options.max_frame_bytes + junk.size() + 64);
  }
  EXPECT_EQ(parser.stats().oversize_parts, 1u);
  const Bytes a = fake_jpeg(100, 25);
  const auto frames = feed_all(parser, bytes(part(a)));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].data, a);
}

TEST(MjpegParser, ResetDropsAPartialPart) {
  const Bytes a = fake_jpeg(300, 26), b = fake_jpeg(300, 27);
  const Bytes first = bytes(part(a));
  MjpegParser parser("frame");
  parser.feed(first.data(), first.size() / 2);  // connection dropped mid-frame
  parser.reset();
  const auto frames = feed_all(parser, bytes(part(b)));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].data, b);
}
