// Dense disparity on a rectified pair: OpenCV's StereoBM / StereoSGBM (modes SGBM, 3WAY, HH, HH4)
// and the WLS filter with left-right confidence (opencv_contrib ximgproc), optionally matching at
// half resolution with the WLS guided by the full-resolution left image.
#pragma once

#include "multicam_localization/stereo/rectification.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include <string>

namespace mcl::stereo {

enum class MatchMethod { kBm, kSgbm, kSgbm3way, kHh, kHh4 };
/// The method's name as match_method_from_name reads it: "bm", "sgbm", "sgbm3way", "hh", "hh4".
std::string name_of(MatchMethod method);
// "bm", "sgbm", "sgbm3way" (or "3way"), "hh", "hh4". Throws std::invalid_argument listing them.
MatchMethod match_method_from_name(const std::string& name);

// Where the matchers run. The WLS filter always runs at full resolution, guided by the left image.
enum class MatchScale {
  kFull,       // both views matched at full resolution (OpenCV's sample pipeline)
  kHalfRight,  // left view at full resolution, the right-view matcher (only used for the WLS
               // left-right confidence) at half resolution: 1/8 of its cost, same accuracy class
  kHalf,       // both at half resolution (the source's choice: fastest, loses fine structures)
};
/// The scale's name as match_scale_from_name reads it: "full", "half_right", "half".
std::string name_of(MatchScale scale);
MatchScale match_scale_from_name(const std::string& name);  // "full", "half_right", "half"

struct MatcherParams {
  MatchMethod method = MatchMethod::kSgbm3way;
  // Disparity search range in full-resolution pixels: [min_disparity, min_disparity + num_disparities).
  // num_disparities must be a positive multiple of 16 (see num_disparities_for_depth).
  int min_disparity = 0;
  int num_disparities = 64;
  int block_size = 3;      // odd; StereoBM needs >= 5
  int prefilter_cap = 63;  // SGBM 1..63, BM 1..63
  int p1 = 0;              // SGBM smoothness penalties; 0 = OpenCV's advice 8*bs^2 and 32*bs^2
  int p2 = 0;
  int uniqueness_ratio = 10;  // percent
  int speckle_window_size = 100;
  int speckle_range = 32;   // in 1/16 px when filtering, as OpenCV takes it
  int disp12_max_diff = 1;  // matcher's own left-right check in px; < 0 disables
  int bm_texture_threshold = 10;
  int bm_prefilter_size = 9;

  bool wls = true;
  // Measured on the aloe pair (test_stereo, bench_stereo): lambda 1000 / sigma 0.6 gives about a
  // third fewer bad-2 pixels than the source's lambda 8000 / sigma 1.5, which smooths across depth edges.
  double wls_lambda = 1000.0;
  double wls_sigma = 0.6;
  int wls_lrc_threshold = 24;  // left-right consistency threshold of the confidence, in 1/16 px
  // bench_stereo (aloe 640x480): half runs ~5x faster than OpenCV's full-resolution SGBM_3WAY+WLS
  // with bad-2 below plain SGBM's (bad-1 is worse); half_right keeps bad-1 and bad-2 well below plain
  // SGBM at ~2.3x the peer's speed.
  MatchScale scale = MatchScale::kHalf;
  // Run the right-view matcher on a second thread while the left one runs. Off by default:
  // StereoSGBM 3WAY and the WLS filter already use both cores, and bench_stereo measures the extra
  // thread as no faster (aloe 640x480) to 15 % slower (full size).
  bool parallel_views = false;

  // Empty when usable, otherwise what is wrong.
  std::string validate() const;
};
// What the matchers accept nearest to p, as the stereo_avoidance node snaps its reconfigure values:
// num_disparities rounded up to a multiple of 16, block_size up to odd, and at least 5 for BM.
MatcherParams snapped(MatcherParams p);
// "<method> <scale>[ + WLS]", e.g. "sgbm3way half + WLS".
std::string describe(const MatcherParams& p);

// Smallest multiple of 16 covering disparities from min_disparity up to the one of min_depth_m
// (given the rectified geometry): the search range the calibration allows.
int num_disparities_for_depth(const RectifiedGeometry& geometry, double min_depth_m, int min_disparity = 0);

struct StageTimes {
  double downscale_ms = 0;
  double left_ms = 0;
  double right_ms = 0;  // overlaps left_ms when parallel_views
  double wls_ms = 0;
  double convert_ms = 0;
  double total_ms = 0;
};

struct DisparityResult {
  cv::Mat disparity;   // CV_32F, pixels at input resolution; NaN where invalid
  cv::Mat confidence;  // CV_32F in [0, 1] (WLS confidence), empty without WLS
  cv::Rect valid_roi;  // where the matcher can give a disparity at all (left border excluded)
  StageTimes times;
};

class DisparityMatcher {
 public:
  // Throws std::invalid_argument with MatcherParams::validate's reason.
  explicit DisparityMatcher(const MatcherParams& params = MatcherParams());
  void set_params(const MatcherParams& params);
  const MatcherParams& params() const { return params_; }

  // left/right: rectified 8-bit grey images of the same size. The result's buffers are reused
  // across calls (copy them to keep a frame). Throws std::invalid_argument on bad input.
  const DisparityResult& compute(const cv::Mat& left, const cv::Mat& right);

 private:
  /// Makes the matchers and the WLS filter from params_ (at half resolution where params_.scale says so).
  void build();
  /// Runs the left matcher (and the right one, for WLS) at the scale params_ say; fills their stage times.
  void match_views(const cv::Mat& left, const cv::Mat& right, StageTimes& times);
  /// The left view's 16-bit (1/16 px) disparity at full resolution, WLS-filtered when params_.wls.
  const cv::Mat& full_resolution_disparity(const cv::Mat& left, cv::Rect roi, StageTimes& times);
  MatcherParams params_;
  cv::Ptr<cv::StereoMatcher> left_matcher_;
  cv::Ptr<cv::StereoMatcher> right_matcher_;
  cv::Ptr<cv::ximgproc::DisparityWLSFilter> wls_;
  cv::Mat left_half_, right_half_, left_raw_, right_raw_, left_up_, right_up_, filtered_;
  DisparityResult result_;
};

// The plain OpenCV peer the benchmarks and tests compare against: one StereoSGBM (or StereoBM)
// configured from `params` at full resolution, no WLS, float pixels with NaN where invalid.
cv::Mat opencv_disparity(const MatcherParams& params, const cv::Mat& left, const cv::Mat& right);

// Ground-truth comparison (Middlebury style): among pixels inside `roi` whose ground truth is
// known (> 0), the share whose disparity is invalid or off by more than threshold_px.
struct BadPixelStats {
  double bad1 = 0;               // share (0..1) off by > 1 px or invalid
  double bad2 = 0;               // share off by > 2 px or invalid
  double density = 0;            // share with a valid disparity
  double mean_abs_error_px = 0;  // over the valid ones
  long evaluated = 0;
};
/// The statistics above over roi (empty: the whole image); a non-finite disparity counts as invalid.
/// @throws std::invalid_argument unless both are CV_32F of the same size.
BadPixelStats bad_pixel_stats(const cv::Mat& disparity, const cv::Mat& ground_truth, cv::Rect roi = cv::Rect());

}  // namespace mcl::stereo
