#include "multicam_localization/stereo/pfm.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace mcl::stereo {
namespace {

bool host_little_endian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

}  // namespace

void write_pfm(const std::string& path, const cv::Mat& disparity) {
  if (disparity.type() != CV_32F || disparity.empty())
    throw std::runtime_error("write_pfm: need a non-empty CV_32F image");
  io::write_file_atomically(path, [&](std::ostream& out) {
    out << "Pf\n" << disparity.cols << " " << disparity.rows << "\n" << (host_little_endian() ? "-1.0" : "1.0") << "\n";
    std::vector<float> row(disparity.cols);
    const float inf = std::numeric_limits<float>::infinity();
    for (int y = disparity.rows - 1; y >= 0; --y) {
      const float* d = disparity.ptr<float>(y);
      for (int x = 0; x < disparity.cols; ++x) row[x] = std::isnan(d[x]) ? inf : d[x];
      out.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size() * sizeof(float)));
    }
  });
}

cv::Mat read_pfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read PFM file '" + path + "'");
  std::string magic;
  int width = 0, height = 0;
  double scale = 0;
  in >> magic >> width >> height >> scale;
  if (magic != "Pf") throw std::runtime_error(path + ": not a grey PFM (magic '" + magic + "', expected 'Pf')");
  if (!in || width <= 0 || height <= 0 || scale == 0) throw std::runtime_error(path + ": malformed PFM header");
  in.get();  // the single whitespace after the scale
  cv::Mat out(height, width, CV_32F);
  const bool swap = (scale < 0) != host_little_endian();
  for (int y = height - 1; y >= 0; --y) {
    float* row = out.ptr<float>(y);
    in.read(reinterpret_cast<char*>(row), static_cast<std::streamsize>(width * sizeof(float)));
    if (!in) throw std::runtime_error(path + ": PFM data is truncated");
    if (swap) {
      for (int x = 0; x < width; ++x) {
        uint32_t v;
        std::memcpy(&v, &row[x], 4);
        v = __builtin_bswap32(v);
        std::memcpy(&row[x], &v, 4);
      }
    }
  }
  return out;
}

}  // namespace mcl::stereo

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mcl::stereo {

cv::Mat read_ground_truth_disparity(const std::string& path, double scale) {
  if (!(scale > 0)) throw std::invalid_argument("read_ground_truth_disparity: scale must be positive");
  cv::Mat gt;
  if (path.size() > 4 && path.substr(path.size() - 4) == ".pfm") {
    gt = read_pfm(path);
    gt.setTo(0.0f, gt != gt);  // NaN
    gt.setTo(0.0f, gt == std::numeric_limits<float>::infinity());
  } else {
    const cv::Mat raw = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
    if (raw.empty()) throw std::runtime_error("cannot read ground-truth disparity '" + path + "'");
    raw.convertTo(gt, CV_32F);
  }
  if (scale != 1.0) {
    cv::Mat small;
    cv::resize(gt, small, cv::Size(), scale, scale, cv::INTER_NEAREST);
    gt = small * scale;
  }
  return gt;
}

}  // namespace mcl::stereo
