#include "multicam_localization/ingest/jpeg_codec.hpp"

#include <turbojpeg.h>

#include <utility>

namespace mcl::ingest {

namespace {

std::string subsampling_name(int subsamp) {
  switch (subsamp) {
    case TJSAMP_444:
      return "4:4:4";
    case TJSAMP_422:
      return "4:2:2";
    case TJSAMP_420:
      return "4:2:0";
    case TJSAMP_GRAY:
      return "gray";
    case TJSAMP_440:
      return "4:4:0";
    case TJSAMP_411:
      return "4:1:1";
    default:
      return "unknown";
  }
}

std::string tj_error(void* handle) { return tjGetErrorStr2(static_cast<tjhandle>(handle)); }

tjhandle new_decompressor() {
  tjhandle handle = tjInitDecompress();
  if (!handle)
    throw std::runtime_error(std::string("TurboJPEG: cannot create a decompressor: ") + tjGetErrorStr2(nullptr));
  return handle;
}

}  // namespace

JpegDecoder::JpegDecoder(size_t max_pixels) : handle_(new_decompressor()), max_pixels_(max_pixels) {}

// libjpeg-turbo 2.1 keeps a failed decompressor's state ("Bogus marker length" on every later
// frame once one header failed), so a handle that saw an error is never used again.
void JpegDecoder::replace_handle() {
  tjhandle fresh = new_decompressor();
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
  handle_ = fresh;
}

JpegError JpegDecoder::fail(const std::string& what) {
  const std::string message = what + tj_error(handle_);
  replace_handle();
  return JpegError(message);
}

JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

JpegDecoder::JpegDecoder(JpegDecoder&& other) noexcept
    : handle_(std::exchange(other.handle_, nullptr)),
      max_pixels_(other.max_pixels_),
      last_warning_(std::move(other.last_warning_)) {}

JpegDecoder& JpegDecoder::operator=(JpegDecoder&& other) noexcept {
  if (this != &other) {
    if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
    handle_ = std::exchange(other.handle_, nullptr);
    max_pixels_ = other.max_pixels_;
    last_warning_ = std::move(other.last_warning_);
  }
  return *this;
}

cv::Size JpegDecoder::scaled_size(int width, int height, int scale_denominator) {
  if (scale_denominator != 1 && scale_denominator != 2 && scale_denominator != 4 && scale_denominator != 8) {
    throw std::invalid_argument("JPEG scaled decode: scale_denominator must be 1, 2, 4 or 8, got " +
                                std::to_string(scale_denominator));
  }
  const tjscalingfactor factor{1, scale_denominator};
  return {TJSCALED(width, factor), TJSCALED(height, factor)};
}

JpegHeader JpegDecoder::read_header(const uint8_t* data, size_t size) {
  if (!handle_) throw JpegError("JPEG decoder was moved from");
  if (data == nullptr || size < 4) throw JpegError("not a JPEG: " + std::to_string(size) + " bytes");
  if (data[0] != 0xFF || data[1] != 0xD8) throw JpegError("not a JPEG: missing the SOI marker (FF D8)");
  int width = 0, height = 0, subsamp = -1, colorspace = -1;
  if (tjDecompressHeader3(static_cast<tjhandle>(handle_), data, static_cast<unsigned long>(size), &width, &height,
                          &subsamp, &colorspace) != 0) {
    throw fail("bad JPEG header: ");
  }
  if (width <= 0 || height <= 0) throw JpegError("bad JPEG header: zero image size");
  if (static_cast<size_t>(width) * static_cast<size_t>(height) > max_pixels_) {
    throw JpegError("JPEG announces " + std::to_string(width) + "x" + std::to_string(height) +
                    " pixels, more than the decoder's limit of " + std::to_string(max_pixels_));
  }
  JpegHeader header;
  header.width = width;
  header.height = height;
  header.grayscale = colorspace == TJCS_GRAY || subsamp == TJSAMP_GRAY;
  header.subsampling = subsampling_name(subsamp);
  return header;
}

void JpegDecoder::decode_into(const uint8_t* data, size_t size, cv::Mat& out, const DecodeOptions& options) {
  const JpegHeader header = read_header(data, size);
  const cv::Size out_size = scaled_size(header.width, header.height, options.scale_denominator);
  const bool mono = options.format == PixelFormat::kMono8;
  const int type = mono ? CV_8UC1 : CV_8UC3;
  out.create(out_size, type);     // no-op when size and type already match
  int flags = TJFLAG_LIMITSCANS;  // refuse progressive "scan bombs" (CPU exhaustion on hostile input)
  if (options.fast_dct) flags |= TJFLAG_FASTDCT;
  if (options.fast_upsample) flags |= TJFLAG_FASTUPSAMPLE;
  if (options.strict) flags |= TJFLAG_STOPONWARNING;
  last_warning_.clear();
  const int rc =
      tjDecompress2(static_cast<tjhandle>(handle_), data, static_cast<unsigned long>(size), out.data, out_size.width,
                    static_cast<int>(out.step[0]), out_size.height, mono ? TJPF_GRAY : TJPF_BGR, flags);
  if (rc != 0) {
    if (!options.strict && tjGetErrorCode(static_cast<tjhandle>(handle_)) == TJERR_WARNING) {
      last_warning_ = tj_error(handle_);
      replace_handle();  // a warning (corrupt data) leaves the same state behind as an error
      return;
    }
    throw fail("JPEG decode failed: ");
  }
}

cv::Mat JpegDecoder::decode(const uint8_t* data, size_t size, const DecodeOptions& options) {
  cv::Mat out;
  decode_into(data, size, out, options);
  return out;
}

JpegEncoder::JpegEncoder() : handle_(tjInitCompress()) {
  if (!handle_)
    throw std::runtime_error(std::string("TurboJPEG: cannot create a compressor: ") + tjGetErrorStr2(nullptr));
}

JpegEncoder::~JpegEncoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

std::vector<uint8_t> JpegEncoder::encode(const cv::Mat& image, int quality) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw std::invalid_argument("JPEG encode needs a non-empty 8-bit BGR or grayscale image");
  }
  if (quality < 1 || quality > 100)
    throw std::invalid_argument("JPEG quality must be 1..100, got " + std::to_string(quality));
  const cv::Mat src = image.isContinuous() ? image : image.clone();
  const bool mono = src.channels() == 1;
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  const int rc =
      tjCompress2(static_cast<tjhandle>(handle_), src.data, src.cols, static_cast<int>(src.step[0]), src.rows,
                  mono ? TJPF_GRAY : TJPF_BGR, &buffer, &size, mono ? TJSAMP_GRAY : TJSAMP_420, quality, 0);
  if (rc != 0) {
    if (buffer) tjFree(buffer);
    throw std::runtime_error("JPEG encode failed: " + tj_error(handle_));
  }
  std::vector<uint8_t> jpeg(buffer, buffer + size);
  tjFree(buffer);
  return jpeg;
}

}  // namespace mcl::ingest
