#include "multicam_localization/stereo/disparity.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <stdexcept>

namespace mcl::stereo {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

int round_up16(int n) { return ((n + 15) / 16) * 16; }

cv::Ptr<cv::StereoMatcher> make_matcher(const MatcherParams& p, int min_disparity, int num_disparities) {
  if (p.method == MatchMethod::kBm) {
    auto bm = cv::StereoBM::create(num_disparities, p.block_size);
    bm->setMinDisparity(min_disparity);
    bm->setPreFilterCap(std::min(p.prefilter_cap, 63));
    bm->setPreFilterSize(p.bm_prefilter_size);
    bm->setTextureThreshold(p.bm_texture_threshold);
    bm->setUniquenessRatio(p.uniqueness_ratio);
    bm->setSpeckleWindowSize(p.speckle_window_size);
    bm->setSpeckleRange(p.speckle_range);
    bm->setDisp12MaxDiff(p.disp12_max_diff);
    return bm;
  }
  int mode = cv::StereoSGBM::MODE_SGBM_3WAY;
  switch (p.method) {
    case MatchMethod::kSgbm:
      mode = cv::StereoSGBM::MODE_SGBM;
      break;
    case MatchMethod::kHh:
      mode = cv::StereoSGBM::MODE_HH;
      break;
    case MatchMethod::kHh4:
      mode = cv::StereoSGBM::MODE_HH4;
      break;
    default:
      break;
  }
  const int area = p.block_size * p.block_size;  // grey images: one channel
  return cv::StereoSGBM::create(min_disparity, num_disparities, p.block_size, p.p1 > 0 ? p.p1 : 8 * area,
                                p.p2 > 0 ? p.p2 : 32 * area, p.disp12_max_diff, p.prefilter_cap, p.uniqueness_ratio,
                                p.speckle_window_size, p.speckle_range, mode);
}

// Half-resolution disparity (CV_16S, 1/16 px) -> full resolution: nearest neighbour, values doubled.
void upscale_disparity(const cv::Mat& half, cv::Size full, cv::Mat& out) {
  cv::resize(half, out, full, 0, 0, cv::INTER_NEAREST);
  out *= 2;  // saturating: invalid markers stay far below any valid value
}

// 16-bit fixed point (1/16 px) -> float pixels, NaN below min_disparity or outside roi.
void to_float(const cv::Mat& fixed, int min_disparity, cv::Rect roi, cv::Mat& out) {
  out.create(fixed.size(), CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int min_fixed = min_disparity * 16;
  for (int y = 0; y < fixed.rows; ++y) {
    const short* in = fixed.ptr<short>(y);
    float* o = out.ptr<float>(y);
    const bool row_in = y >= roi.y && y < roi.y + roi.height;
    for (int x = 0; x < fixed.cols; ++x) {
      const bool inside = row_in && x >= roi.x && x < roi.x + roi.width;
      o[x] = (inside && in[x] >= min_fixed) ? in[x] * (1.0f / 16.0f) : nan;
    }
  }
}

// Where a matcher with this range and block can answer at all (OpenCV's own valid-ROI rule).
cv::Rect matcher_roi(cv::Size size, int min_disparity, int num_disparities, int block_size) {
  const int r = block_size / 2;
  const int x0 = std::max(0, min_disparity + num_disparities - 1) + r;
  const int x1 = std::min(size.width, size.width + std::min(0, min_disparity)) - r;
  const int y0 = r, y1 = size.height - r;
  if (x1 <= x0 || y1 <= y0) return cv::Rect();
  return cv::Rect(x0, y0, x1 - x0, y1 - y0);
}

// Throws std::invalid_argument unless left and right are 8-bit grey images of one size wide
// enough for p's disparity range.
void check_stereo_pair(const cv::Mat& left, const cv::Mat& right, const MatcherParams& p) {
  if (left.empty() || right.empty() || left.size() != right.size()) {
    throw std::invalid_argument("disparity: left and right images must be non-empty and of the same size");
  }
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1) {
    throw std::invalid_argument("disparity: images must be 8-bit grey (rectify them first)");
  }
  const cv::Size size = left.size();
  if (size.width <= p.min_disparity + p.num_disparities + p.block_size) {
    throw std::invalid_argument("disparity: image width " + std::to_string(size.width) +
                                " px leaves nothing to match with num_disparities " +
                                std::to_string(p.num_disparities));
  }
}

}  // namespace

std::string name_of(MatchMethod method) {
  switch (method) {
    case MatchMethod::kBm:
      return "bm";
    case MatchMethod::kSgbm:
      return "sgbm";
    case MatchMethod::kSgbm3way:
      return "sgbm3way";
    case MatchMethod::kHh:
      return "hh";
    case MatchMethod::kHh4:
      return "hh4";
  }
  return "?";
}

MatchMethod match_method_from_name(const std::string& name) {
  if (name == "bm") return MatchMethod::kBm;
  if (name == "sgbm") return MatchMethod::kSgbm;
  if (name == "sgbm3way" || name == "3way") return MatchMethod::kSgbm3way;
  if (name == "hh") return MatchMethod::kHh;
  if (name == "hh4") return MatchMethod::kHh4;
  throw std::invalid_argument("unknown stereo method '" + name + "': use bm, sgbm, sgbm3way, hh or hh4");
}

std::string name_of(MatchScale scale) {
  switch (scale) {
    case MatchScale::kFull:
      return "full";
    case MatchScale::kHalfRight:
      return "half_right";
    case MatchScale::kHalf:
      return "half";
  }
  return "?";
}

MatcherParams snapped(MatcherParams p) {
  p.num_disparities = round_up16(p.num_disparities);
  if (p.block_size % 2 == 0) ++p.block_size;
  if (p.method == MatchMethod::kBm && p.block_size < 5) p.block_size = 5;
  return p;
}

std::string describe(const MatcherParams& p) {
  return name_of(p.method) + " " + name_of(p.scale) + (p.wls ? " + WLS" : "");
}

MatchScale match_scale_from_name(const std::string& name) {
  if (name == "full") return MatchScale::kFull;
  if (name == "half_right") return MatchScale::kHalfRight;
  if (name == "half") return MatchScale::kHalf;
  throw std::invalid_argument("unknown match scale '" + name + "': use full, half_right or half");
}

std::string MatcherParams::validate() const {
  if (num_disparities <= 0 || num_disparities % 16 != 0) {
    return "num_disparities must be a positive multiple of 16 (got " + std::to_string(num_disparities) + ")";
  }
  if (block_size < 1 || block_size % 2 == 0)
    return "block_size must be odd and positive (got " + std::to_string(block_size) + ")";
  if (method == MatchMethod::kBm && (block_size < 5 || block_size > 255))
    return "StereoBM needs block_size between 5 and 255";
  if (method == MatchMethod::kBm && (bm_prefilter_size < 5 || bm_prefilter_size > 255 || bm_prefilter_size % 2 == 0)) {
    return "bm_prefilter_size must be odd between 5 and 255";
  }
  if (block_size > 31 && method != MatchMethod::kBm) return "StereoSGBM block_size must be at most 31";
  if (prefilter_cap < 1 || prefilter_cap > 63) return "prefilter_cap must be between 1 and 63";
  if (p1 < 0 || p2 < 0 || (p2 > 0 && p1 > 0 && p2 <= p1)) return "need 0 <= p1 < p2 (0 = automatic)";
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) return "uniqueness_ratio must be a percentage (0..100)";
  if (speckle_window_size < 0 || speckle_range < 0) return "speckle_window_size and speckle_range must be >= 0";
  if (wls && (!(wls_lambda > 0) || !(wls_sigma > 0))) return "wls_lambda and wls_sigma must be positive";
  return "";
}

int num_disparities_for_depth(const RectifiedGeometry& geometry, double min_depth_m, int min_disparity) {
  const double d_max = geometry.disparity_px(min_depth_m);
  return std::max(16, round_up16(static_cast<int>(std::ceil(d_max)) + 1 - min_disparity));
}

DisparityMatcher::DisparityMatcher(const MatcherParams& params) { set_params(params); }

void DisparityMatcher::set_params(const MatcherParams& params) {
  const std::string why = params.validate();
  if (!why.empty()) throw std::invalid_argument("stereo matcher: " + why);
  params_ = params;
  build();
}

void DisparityMatcher::build() {
  const auto& p = params_;
  const int min_h = p.min_disparity / 2;
  // Half-resolution range covering the full one: floor the start, round the count up to 16.
  const int nd_h = round_up16((p.num_disparities + 1) / 2 + (p.min_disparity % 2 != 0 ? 1 : 0));
  cv::Ptr<cv::StereoMatcher> half = make_matcher(p, min_h, nd_h);
  cv::Ptr<cv::StereoMatcher> full = make_matcher(p, p.min_disparity, p.num_disparities);
  left_matcher_ = p.scale == MatchScale::kHalf ? half : full;
  right_matcher_ = cv::ximgproc::createRightMatcher(p.scale == MatchScale::kFull ? full : half);
  // The filter only reads the matcher's range and block size; the full-resolution ones because the
  // filter always works on full-resolution disparities (half-resolution ones are upscaled first).
  wls_ = cv::ximgproc::createDisparityWLSFilter(full);
  wls_->setLambda(p.wls_lambda);
  wls_->setSigmaColor(p.wls_sigma);
  wls_->setLRCthresh(p.wls_lrc_threshold);
}

const DisparityResult& DisparityMatcher::compute(const cv::Mat& left, const cv::Mat& right) {
  check_stereo_pair(left, right, params_);
  const auto& p = params_;
  const cv::Size size = left.size();
  StageTimes times;
  const auto t_start = Clock::now();
  match_views(left, right, times);
  const cv::Rect roi = matcher_roi(size, p.min_disparity, p.num_disparities, p.block_size);
  const cv::Mat& fixed = full_resolution_disparity(left, roi, times);
  const auto t_conv = Clock::now();
  to_float(fixed, p.min_disparity, roi, result_.disparity);
  if (p.wls) {
    const cv::Mat conf = wls_->getConfidenceMap();
    conf.convertTo(result_.confidence, CV_32F, 1.0 / 255.0);
  } else {
    result_.confidence.release();
  }
  times.convert_ms = ms_since(t_conv);
  times.total_ms = ms_since(t_start);
  result_.valid_roi = roi;
  result_.times = times;
  return result_;
}

void DisparityMatcher::match_views(const cv::Mat& left, const cv::Mat& right, StageTimes& times) {
  const auto& p = params_;
  const cv::Size size = left.size();
  const bool need_half = p.scale == MatchScale::kHalf || (p.wls && p.scale == MatchScale::kHalfRight);
  if (need_half) {
    const auto t0 = Clock::now();
    const cv::Size half((size.width + 1) / 2, (size.height + 1) / 2);
    cv::resize(left, left_half_, half, 0, 0, cv::INTER_AREA);
    cv::resize(right, right_half_, half, 0, 0, cv::INTER_AREA);
    times.downscale_ms = ms_since(t0);
  }
  const bool half_left = p.scale == MatchScale::kHalf;
  const bool right_half = p.scale != MatchScale::kFull;
  const cv::Mat& l_in = half_left ? left_half_ : left;
  const cv::Mat& r_in = half_left ? right_half_ : right;

  auto run_right = [&] {
    const auto t0 = Clock::now();
    if (right_half) {
      right_matcher_->compute(right_half_, left_half_, right_raw_);
    } else {
      right_matcher_->compute(right, left, right_raw_);
    }
    times.right_ms = ms_since(t0);
  };
  std::future<void> right_job;
  if (p.wls && p.parallel_views) right_job = std::async(std::launch::async, run_right);
  {
    const auto t0 = Clock::now();
    left_matcher_->compute(l_in, r_in, left_raw_);
    times.left_ms = ms_since(t0);
  }
  if (p.wls) {
    if (right_job.valid())
      right_job.get();
    else
      run_right();
  }
}

const cv::Mat& DisparityMatcher::full_resolution_disparity(const cv::Mat& left, cv::Rect roi, StageTimes& times) {
  const auto& p = params_;
  const cv::Size size = left.size();
  const cv::Mat* fixed = &left_raw_;
  if (p.scale == MatchScale::kHalf) {
    upscale_disparity(left_raw_, size, left_up_);
    fixed = &left_up_;
  }
  if (p.wls) {
    const auto t0 = Clock::now();
    const cv::Mat* right_fixed = &right_raw_;
    if (p.scale != MatchScale::kFull) {
      upscale_disparity(right_raw_, size, right_up_);
      right_fixed = &right_up_;
    }
    wls_->filter(*fixed, left, filtered_, *right_fixed, roi);
    fixed = &filtered_;
    times.wls_ms = ms_since(t0);
  }
  return *fixed;
}

cv::Mat opencv_disparity(const MatcherParams& params, const cv::Mat& left, const cv::Mat& right) {
  const std::string why = params.validate();
  if (!why.empty()) throw std::invalid_argument("stereo matcher: " + why);
  auto matcher = make_matcher(params, params.min_disparity, params.num_disparities);
  cv::Mat fixed, out;
  matcher->compute(left, right, fixed);
  to_float(fixed, params.min_disparity, cv::Rect(0, 0, left.cols, left.rows), out);
  return out;
}

BadPixelStats bad_pixel_stats(const cv::Mat& disparity, const cv::Mat& ground_truth, cv::Rect roi) {
  if (disparity.type() != CV_32F || ground_truth.type() != CV_32F || disparity.size() != ground_truth.size()) {
    throw std::invalid_argument("bad_pixel_stats: disparity and ground truth must be CV_32F of the same size");
  }
  if (roi.area() == 0) roi = cv::Rect(0, 0, disparity.cols, disparity.rows);
  roi &= cv::Rect(0, 0, disparity.cols, disparity.rows);
  BadPixelStats s;
  long bad1 = 0, bad2 = 0, valid = 0;
  double abs_sum = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* g = ground_truth.ptr<float>(y);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      if (!(g[x] > 0)) continue;
      ++s.evaluated;
      if (!std::isfinite(d[x])) {
        ++bad1;
        ++bad2;
        continue;
      }
      ++valid;
      const double e = std::abs(d[x] - g[x]);
      abs_sum += e;
      bad1 += e > 1.0;
      bad2 += e > 2.0;
    }
  }
  if (s.evaluated == 0) return s;
  s.bad1 = static_cast<double>(bad1) / s.evaluated;
  s.bad2 = static_cast<double>(bad2) / s.evaluated;
  s.density = static_cast<double>(valid) / s.evaluated;
  s.mean_abs_error_px = valid ? abs_sum / valid : 0.0;
  return s;
}

}  // namespace mcl::stereo
