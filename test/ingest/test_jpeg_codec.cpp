// JpegDecoder/JpegEncoder against OpenCV's own JPEG reader (an independent implementation path:
// cv::imdecode with its IMREAD_REDUCED_* modes) on real photographs.
#include "multicam_localization/ingest/jpeg_codec.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <iterator>
#include <random>

using mcl::ingest::DecodeOptions;
using mcl::ingest::JpegDecoder;
using mcl::ingest::JpegEncoder;
using mcl::ingest::JpegError;
using mcl::ingest::PixelFormat;

namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const std::string kBaboon = std::string(MCL_OPENCV_DATA_DIR) + "/baboon.jpg";  // 512x512 colour
const std::string kFruits = std::string(MCL_OPENCV_DATA_DIR) + "/fruits.jpg";  // 512x480 colour
const std::string kLeft01 = std::string(MCL_OPENCV_DATA_DIR) + "/left01.jpg";  // 640x480 grayscale

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  const cv::Scalar m = cv::mean(diff);
  return (m[0] + m[1] + m[2]) / a.channels();
}

}  // namespace

TEST(JpegDecoder, HeaderOnlyGivesSizeAndSubsampling) {
  JpegDecoder decoder;
  const auto fruits = read_bytes(kFruits);
  const auto header = decoder.read_header(fruits.data(), fruits.size());
  EXPECT_EQ(header.width, 512);
  EXPECT_EQ(header.height, 480);
  EXPECT_FALSE(header.grayscale);
  const auto left = read_bytes(kLeft01);
  const auto gray = decoder.read_header(left.data(), left.size());
  EXPECT_EQ(gray.width, 640);
  EXPECT_EQ(gray.height, 480);
  EXPECT_TRUE(gray.grayscale);
  EXPECT_EQ(gray.subsampling, "gray");
}

TEST(JpegDecoder, FullDecodeMatchesOpenCv) {
  JpegDecoder decoder;
  for (const auto& path : {kBaboon, kFruits}) {
    const auto jpeg = read_bytes(path);
    const cv::Mat ours = decoder.decode(jpeg);
    const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_COLOR);
    ASSERT_EQ(ours.type(), CV_8UC3);
    ASSERT_EQ(ours.size(), reference.size());
    EXPECT_LT(mean_abs_diff(ours, reference), 0.5) << path;
    EXPECT_TRUE(decoder.last_warning().empty());
  }
}

TEST(JpegDecoder, ScaledDecodeMatchesOpenCvReducedModes) {
  JpegDecoder decoder;
  const auto jpeg = read_bytes(kFruits);
  const std::pair<int, int> modes[] = {
      {2, cv::IMREAD_REDUCED_COLOR_2}, {4, cv::IMREAD_REDUCED_COLOR_4}, {8, cv::IMREAD_REDUCED_COLOR_8}};
  for (const auto& [denominator, mode] : modes) {
    DecodeOptions options;
    options.scale_denominator = denominator;
    const cv::Mat ours = decoder.decode(jpeg, options);
    const cv::Mat reference = cv::imdecode(jpeg, mode);
    ASSERT_EQ(ours.size(), cv::Size(512 / denominator, 480 / denominator));
    ASSERT_EQ(ours.size(), reference.size());
    EXPECT_LT(mean_abs_diff(ours, reference), 1.0) << "1/" << denominator;
  }
}

TEST(JpegDecoder, ScaledSizeRoundsUpForOddImages) {
  JpegEncoder encoder;
  cv::Mat image(77, 101, CV_8UC3, cv::Scalar(10, 120, 200));
  const auto jpeg = encoder.encode(image, 90);
  JpegDecoder decoder;
  DecodeOptions quarter;
  quarter.scale_denominator = 4;
  EXPECT_EQ(decoder.decode(jpeg, quarter).size(), cv::Size(26, 20));
  EXPECT_EQ(JpegDecoder::scaled_size(101, 77, 2), cv::Size(51, 39));
  EXPECT_THROW(JpegDecoder::scaled_size(101, 77, 3), std::invalid_argument);
  DecodeOptions bad;
  bad.scale_denominator = 3;
  EXPECT_THROW(decoder.decode(jpeg, bad), std::invalid_argument);
}

TEST(JpegDecoder, DirectGrayscaleMatchesOpenCv) {
  JpegDecoder decoder;
  DecodeOptions gray;
  gray.format = PixelFormat::kMono8;
  for (const auto& path : {kBaboon, kLeft01}) {
    const auto jpeg = read_bytes(path);
    const cv::Mat ours = decoder.decode(jpeg, gray);
    const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
    ASSERT_EQ(ours.type(), CV_8UC1);
    ASSERT_EQ(ours.size(), reference.size());
    EXPECT_LT(mean_abs_diff(ours, reference), 1.0) << path;
  }
  // A grayscale JPEG decoded to BGR gives three equal channels.
  const auto left = read_bytes(kLeft01);
  const cv::Mat bgr = decoder.decode(left);
  std::vector<cv::Mat> channels;
  cv::split(bgr, channels);
  EXPECT_EQ(cv::norm(channels[0], channels[2], cv::NORM_INF), 0.0);
}

TEST(JpegDecoder, DecodeIntoReusesTheBuffer) {
  JpegDecoder decoder;
  const auto jpeg = read_bytes(kBaboon);
  cv::Mat out;
  decoder.decode_into(jpeg.data(), jpeg.size(), out);
  const uchar* buffer = out.data;
  decoder.decode_into(jpeg.data(), jpeg.size(), out);
  EXPECT_EQ(out.data, buffer);
}

TEST(JpegDecoder, RejectsNonJpegWithClearErrors) {
  JpegDecoder decoder;
  const std::vector<uint8_t> empty;
  EXPECT_THROW(decoder.decode(empty), JpegError);
  const std::string html = "<html>401 Unauthorized</html>";
  try {
    decoder.decode(reinterpret_cast<const uint8_t*>(html.data()), html.size());
    FAIL() << "HTML decoded as a JPEG";
  } catch (const JpegError& e) {
    EXPECT_NE(std::string(e.what()).find("SOI"), std::string::npos) << e.what();
  }
}

TEST(JpegDecoder, TruncatedFrameIsAWarningOrAnErrorWhenStrict) {
  JpegDecoder decoder;
  auto jpeg = read_bytes(kBaboon);
  jpeg.resize(jpeg.size() / 2);
  const cv::Mat partial = decoder.decode(jpeg);
  EXPECT_EQ(partial.size(), cv::Size(512, 512));
  EXPECT_FALSE(decoder.last_warning().empty());
  DecodeOptions strict;
  strict.strict = true;
  EXPECT_THROW(decoder.decode(jpeg, strict), JpegError);
}

TEST(JpegDecoder, HostileHeaderAnnouncingAHugeImageIsRefused) {
  auto jpeg = read_bytes(kBaboon);
  // Patch the baseline SOF0 segment (FF C0 len(2) precision(1) height(2) width(2)) to 60000x60000
  // (within libjpeg's 65500 limit: 3.6 Gpx, 10.8 GB as BGR).
  bool patched = false;
  for (size_t i = 2; i + 9 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC0) {
      jpeg[i + 5] = jpeg[i + 7] = 0xEA;
      jpeg[i + 6] = jpeg[i + 8] = 0x60;
      patched = true;
      break;
    }
  }
  ASSERT_TRUE(patched);
  JpegDecoder decoder;
  try {
    decoder.decode(jpeg);
    FAIL() << "a 60000x60000 header was decoded";
  } catch (const JpegError& e) {
    EXPECT_NE(std::string(e.what()).find("limit"), std::string::npos) << e.what();
  }
}

TEST(JpegDecoder, RandomCorruptionNeverCrashes) {
  JpegDecoder decoder;
  const auto original = read_bytes(kFruits);
  std::mt19937 rng(42);
  int decoded = 0, rejected = 0;
  for (int trial = 0; trial < 200; ++trial) {
    auto jpeg = original;
    const int flips = 1 + static_cast<int>(rng() % 20);
    for (int k = 0; k < flips; ++k) jpeg[rng() % jpeg.size()] = static_cast<uint8_t>(rng());
    if (trial % 3 == 0) jpeg.resize(rng() % jpeg.size());
    try {
      const cv::Mat image = decoder.decode(jpeg);
      EXPECT_FALSE(image.empty());
      ++decoded;
    } catch (const JpegError&) {
      ++rejected;
    }
  }
  EXPECT_EQ(decoded + rejected, 200);
}

// The JFIF APP0 segment's length (16) turned into 272 by one damaged byte: libjpeg skips into the
// tables and stops ("SOS before SOF"). TurboJPEG 2.1 keeps that failed state in its handle, so a
// decoder that reused the handle failed every later, good frame the same way: one damaged frame
// blinded a camera.
std::vector<uint8_t> with_bogus_marker_length(std::vector<uint8_t> jpeg) {
  EXPECT_EQ(jpeg[2], 0xFF);
  EXPECT_EQ(jpeg[3], 0xE0);
  jpeg[4] = 0x01;
  return jpeg;
}

TEST(JpegDecoder, OneCorruptHeaderDoesNotPoisonLaterFrames) {
  const auto good = read_bytes(kFruits);
  const cv::Mat reference = cv::imdecode(good, cv::IMREAD_COLOR);
  const auto corrupt = with_bogus_marker_length(good);
  JpegDecoder decoder;
  cv::Mat out;
  for (int frame = 0; frame < 150; ++frame) {
    if (frame == 60) {
      EXPECT_THROW(decoder.decode_into(corrupt.data(), corrupt.size(), out), JpegError);
      continue;
    }
    ASSERT_NO_THROW(decoder.decode_into(good.data(), good.size(), out)) << "frame " << frame;
    ASSERT_LT(mean_abs_diff(out, reference), 0.5) << "frame " << frame;
  }
}

TEST(JpegDecoder, HeaderReadAfterACorruptHeaderStillWorks) {
  const auto good = read_bytes(kFruits);
  const auto corrupt = with_bogus_marker_length(good);
  JpegDecoder decoder;
  EXPECT_THROW(decoder.read_header(corrupt.data(), corrupt.size()), JpegError);
  const auto header = decoder.read_header(good.data(), good.size());
  EXPECT_EQ(header.width, 512);
  EXPECT_EQ(header.height, 480);
}

TEST(JpegDecoder, EveryCorruptionLeavesTheNextGoodFrameDecodable) {
  const auto original = read_bytes(kFruits);
  const cv::Mat reference = cv::imdecode(original, cv::IMREAD_COLOR);
  JpegDecoder decoder;
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    auto jpeg = original;
    // Damage concentrated in the headers (first 700 bytes), where the lasting failures came from.
    const int flips = 1 + static_cast<int>(rng() % 8);
    for (int k = 0; k < flips; ++k) jpeg[2 + rng() % 700] = static_cast<uint8_t>(rng());
    try {
      decoder.decode(jpeg);
    } catch (const JpegError&) {
    }
    cv::Mat next;
    ASSERT_NO_THROW(next = decoder.decode(original)) << "trial " << trial;
    ASSERT_LT(mean_abs_diff(next, reference), 0.5) << "trial " << trial;
    ASSERT_TRUE(decoder.last_warning().empty()) << "trial " << trial << ": " << decoder.last_warning();
  }
}

TEST(JpegEncoder, RoundTripKeepsTheImage) {
  const cv::Mat photo = cv::imread(kBaboon, cv::IMREAD_COLOR);
  ASSERT_FALSE(photo.empty());
  JpegEncoder encoder;
  const auto jpeg = encoder.encode(photo, 95);
  JpegDecoder decoder;
  const cv::Mat back = decoder.decode(jpeg);
  EXPECT_GT(cv::PSNR(photo, back), 30.0);
  // Lower quality, smaller file.
  EXPECT_LT(encoder.encode(photo, 10).size(), jpeg.size() / 3);
  EXPECT_THROW(encoder.encode(cv::Mat(), 90), std::invalid_argument);
  EXPECT_THROW(encoder.encode(photo, 0), std::invalid_argument);
}
