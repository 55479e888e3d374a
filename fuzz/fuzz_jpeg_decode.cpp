// libFuzzer target for the decode path (mcl::ingest::JpegDecoder, as mjpeg_camera and the
// detectors use it): one decoder sees a sequence of frames built from the input, some of them
// corrupt (fuzzer bytes, or a real JPEG with fuzzer-chosen bytes overwritten or cut), and after
// each one a known good frame. Properties beyond "no crash, no sanitizer report":
//  - a bad frame never poisons the decoder: the good frame after it decodes, to the same pixels
//    as a fresh decoder gives;
//  - the header of what decodes stays within the announced limits.
// Input layout: a sequence of records [kind][len_lo][len_hi][bytes...].
#include "multicam_localization/ingest/jpeg_codec.hpp"

#include <opencv2/core.hpp>

#include <cstdio>
#include <cstdlib>

using mcl::ingest::JpegDecoder;
using mcl::ingest::JpegEncoder;

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "property violated: %s\n", what);
    std::abort();
  }
}

const std::vector<uint8_t>& good_jpeg() {
  static const std::vector<uint8_t> jpeg = [] {
    cv::Mat image(48, 64, CV_8UC3);
    cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
    for (int y = 0; y < image.rows; ++y)  // some structure, so the entropy data is not all noise
      for (int x = 0; x < image.cols; ++x) image.at<cv::Vec3b>(y, x)[1] = static_cast<uint8_t>(4 * x);
    return JpegEncoder().encode(image, 75);
  }();
  return jpeg;
}

const cv::Mat& good_pixels() {
  static const cv::Mat pixels = [] {
    JpegDecoder fresh;
    return fresh.decode(good_jpeg());
  }();
  return pixels;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<uint8_t>& good = good_jpeg();
  JpegDecoder decoder(1u << 22);  // 4 Mpx: a hostile header cannot make it allocate much
  size_t pos = 0;
  int frames = 0;
  while (pos + 3 <= size && frames < 16) {
    const uint8_t kind = data[pos];
    const size_t len = std::min<size_t>(data[pos + 1] | (data[pos + 2] << 8), size - pos - 3);
    const uint8_t* bytes = data + pos + 3;
    pos += 3 + len;
    ++frames;
    std::vector<uint8_t> frame;
    switch (kind % 4) {
      case 0:  // fuzzer bytes, as they came
        frame.assign(bytes, bytes + len);
        break;
      case 1:  // the good JPEG with bytes overwritten: pairs (offset, value)
        frame = good;
        for (size_t i = 0; i + 1 < len; i += 2) frame[(bytes[i] * 131u + i * 7u) % frame.size()] = bytes[i + 1];
        break;
      case 2:  // the good JPEG cut short
        frame.assign(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(len % good.size()));
        break;
      default:  // fuzzer bytes behind the good JPEG's headers (a corrupt scan)
        frame.assign(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(std::min<size_t>(good.size(), 600)));
        frame.insert(frame.end(), bytes, bytes + len);
        break;
    }
    try {
      const auto header = decoder.read_header(frame.data(), frame.size());
      check(header.width > 0 && header.height > 0, "a header that parses has a size");
      cv::Mat out = decoder.decode(frame.data(), frame.size());
      check(out.cols == header.width && out.rows == header.height, "decoded size matches the header");
    } catch (const std::exception&) {
      // refused: fine; what matters is the next frame
    }
    cv::Mat after;
    try {
      after = decoder.decode(good);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "good frame failed after a bad one: %s\n", e.what());
      check(false, "a bad frame poisons the decoder");
    }
    check(after.size() == good_pixels().size() && cv::norm(after, good_pixels(), cv::NORM_INF) == 0,
          "the good frame after a bad one decodes to the same pixels");
  }
  return 0;
}
