// JPEG decode/encode on libjpeg-turbo's TurboJPEG API: decode straight to BGR or grayscale, scaled
// decode (1/2, 1/4, 1/8) done inside the IDCT (much cheaper than decoding then resizing), and a
// header-only size query. Bad data throws JpegError; it never crashes or allocates unbounded
// memory, and it never affects a later frame (the TurboJPEG handle is replaced after any error or
// warning). One instance per thread (a TurboJPEG handle is not thread-safe).
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace mcl::ingest {

struct JpegError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class PixelFormat { kBgr8, kMono8 };

struct JpegHeader {
  int width = 0;
  int height = 0;
  bool grayscale = false;   // single-component JPEG
  std::string subsampling;  // "4:4:4", "4:2:2", "4:2:0", "gray", "4:4:0", "4:1:1", "unknown"
};

struct DecodeOptions {
  PixelFormat format = PixelFormat::kBgr8;
  int scale_denominator = 1;   // 1, 2, 4 or 8: output is ceil(width / d) x ceil(height / d)
  bool fast_dct = false;       // faster, slightly less accurate IDCT
  bool fast_upsample = false;  // nearest-neighbour chroma upsampling instead of fancy upsampling
  // Corrupt-but-decodable data (e.g. a truncated frame) is a warning by default: the decoder
  // returns what it could decode and last_warning() says why. true: warnings throw JpegError.
  bool strict = false;
};

class JpegDecoder {
 public:
  // max_pixels bounds the image a header may announce (default 64 Mpx) so a 100-byte hostile
  // header cannot make us allocate gigabytes.
  explicit JpegDecoder(size_t max_pixels = 64u << 20);
  ~JpegDecoder();
  JpegDecoder(JpegDecoder&& other) noexcept;
  JpegDecoder& operator=(JpegDecoder&& other) noexcept;
  /// Not copyable: each decoder owns its TurboJPEG handle.
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;

  // Parses the headers only (no IDCT). Throws JpegError on data that is not a JPEG.
  JpegHeader read_header(const uint8_t* data, size_t size);

  /// Decodes to a new CV_8UC3 BGR or CV_8UC1 image (options.format), scaled by 1/options.scale_denominator.
  /// @throws JpegError for data it cannot decode (and for a warning when options.strict)
  /// @throws std::invalid_argument for a scale_denominator other than 1, 2, 4 or 8
  cv::Mat decode(const uint8_t* data, size_t size, const DecodeOptions& options = {});
  cv::Mat decode(const std::vector<uint8_t>& jpeg, const DecodeOptions& options = {}) {
    return decode(jpeg.data(), jpeg.size(), options);
  }
  // Same, reusing `out`'s buffer when it already has the right size and type (no allocation per
  // frame in a stream).
  void decode_into(const uint8_t* data, size_t size, cv::Mat& out, const DecodeOptions& options = {});

  // The warning of the last successful decode ("" when the data was clean).
  const std::string& last_warning() const { return last_warning_; }

  // Output size of a scaled decode; throws std::invalid_argument for a denominator other than 1/2/4/8.
  static cv::Size scaled_size(int width, int height, int scale_denominator);

 private:
  /// Swaps in a fresh TurboJPEG handle (one that saw an error or a warning keeps bad state).
  void replace_handle();
  // The error for the handle's last failure, after which the handle is replaced.
  JpegError fail(const std::string& what);

  void* handle_ = nullptr;  // tjhandle
  size_t max_pixels_;
  std::string last_warning_;
};

class JpegEncoder {
 public:
  /// Creates the TurboJPEG compressor; throws std::runtime_error when it cannot. Not copyable.
  JpegEncoder();
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;

  // Encodes an 8-bit BGR (CV_8UC3) or grayscale (CV_8UC1) image; quality 1..100, 4:2:0 chroma for
  // colour (what cameras send). Throws std::invalid_argument for another image type.
  std::vector<uint8_t> encode(const cv::Mat& image, int quality);

 private:
  void* handle_ = nullptr;
};

}  // namespace mcl::ingest
