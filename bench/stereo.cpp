// Stereo disparity: time per frame and bad-pixel rates of our default pipeline against plain
// OpenCV (StereoSGBM 3WAY + WLS as in opencv_contrib's disparity_filtering sample, and plain SGBM)
// run in the same process on the same frames. Frames: the real aloe pair from opencv-doc at half
// size cropped to 640x480 (ground truth: aloeGT.png), the full-size aloe pair, and a synthetic
// 640x480 pair (plane + box, exact ground truth). Prints medians and ratios against the peer.
//   bench_stereo [--frames N] [--threads T]
#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/pfm.hpp"
#include "multicam_localization/stereo/rectification.hpp"
#include "multicam_localization/stereo/synthetic.hpp"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace {

using mcl::stereo::MatcherParams;
using Clock = std::chrono::steady_clock;

struct Frame {
  std::string name;
  cv::Mat left, right, gt;
  int num_disparities;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Times fn over `frames` runs after one warm-up, returns the median in ms.
double time_ms(int frames, const std::function<void()>& fn) {
  fn();
  std::vector<double> t;
  for (int i = 0; i < frames; ++i) {
    const auto t0 = Clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return median(t);
}

// The peer, written with OpenCV calls only: opencv_contrib's disparity_filtering sample
// (SGBM 3WAY, WLS lambda 8000 sigma 1.5, left and right matched at full resolution).
cv::Mat opencv_sgbm3way_wls(const cv::Mat& left, const cv::Mat& right, int num_disparities, int block_size) {
  auto left_matcher =
      cv::StereoSGBM::create(0, num_disparities, block_size, 8 * block_size * block_size, 32 * block_size * block_size,
                             1, 63, 10, 100, 32, cv::StereoSGBM::MODE_SGBM_3WAY);
  auto right_matcher = cv::ximgproc::createRightMatcher(left_matcher);
  auto wls = cv::ximgproc::createDisparityWLSFilter(left_matcher);
  wls->setLambda(8000.0);
  wls->setSigmaColor(1.5);
  cv::Mat dl, dr, filtered, out;
  left_matcher->compute(left, right, dl);
  right_matcher->compute(right, left, dr);
  wls->filter(dl, left, filtered, dr);
  filtered.convertTo(out, CV_32F, 1.0 / 16.0);
  const cv::Rect roi = wls->getROI();
  cv::Mat mask = cv::Mat::ones(out.size(), CV_8U);
  mask(roi).setTo(0);
  out.setTo(std::numeric_limits<float>::quiet_NaN(), mask);
  out.setTo(std::numeric_limits<float>::quiet_NaN(), filtered < 0);
  return out;
}

cv::Rect eval_roi(const Frame& f) {
  // Where any matcher with this range can answer: the left num_disparities columns excluded.
  return cv::Rect(f.num_disparities, 0, f.left.cols - f.num_disparities, f.left.rows);
}

void row(const char* frame, const char* name, double ms, double peer_ms, const mcl::stereo::BadPixelStats& s) {
  std::printf("%-14s %-34s %8.1f %7.1f %7.2fx %7.2f %7.2f %7.1f\n", frame, name, ms, 1000.0 / ms, peer_ms / ms,
              100 * s.bad1, 100 * s.bad2, 100 * s.density);
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 15;
  int threads = -1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc)
      frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
  }
  if (threads >= 0) cv::setNumThreads(threads);
  const std::string data = "/usr/share/doc/opencv-doc/examples/data/";
  std::vector<Frame> set;
  {
    cv::Mat l = cv::imread(data + "aloeL.jpg", cv::IMREAD_GRAYSCALE),
            r = cv::imread(data + "aloeR.jpg", cv::IMREAD_GRAYSCALE);
    if (l.empty() || r.empty()) {
      std::fprintf(stderr, "bench_stereo: opencv-doc's aloe pair is missing (%s): install opencv-doc\n", data.c_str());
      return 1;
    }
    const cv::Mat gt_full = mcl::stereo::read_ground_truth_disparity(data + "aloeGT.png");
    cv::Mat lh, rh;
    cv::resize(l, lh, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::resize(r, rh, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    const cv::Mat gt_half = mcl::stereo::read_ground_truth_disparity(data + "aloeGT.png", 0.5);
    const cv::Rect crop(0, (lh.rows - 480) / 2, 640, 480);
    set.push_back({"aloe 640x480", lh(crop).clone(), rh(crop).clone(), gt_half(crop).clone(), 112});
    set.push_back({"aloe 1282x1110", l, r, gt_full, 224});
  }
  {
    const auto g = mcl::stereo::rectified_geometry(
        mcl::stereo::rectified_pair_calibration(640, 480, 500, 319.5, 239.5, 0.12, 319.5));
    // Background at 4 m (15 px), a box at 1.2 m (50 px) in the lower left: the range needs 64.
    auto pair = mcl::stereo::render_synthetic_pair(g, {{4.0}, {1.2, -0.6, -0.1, 0.0, 0.5}});
    set.push_back({"synthetic 640", pair.left, pair.right, pair.disparity, 64});
  }

  std::printf("bench_stereo: median of %d frames, cv::getNumThreads() = %d, %u hardware threads\n", frames,
              cv::getNumThreads(), std::thread::hardware_concurrency());
  std::printf("bad-N: share of ground-truth pixels (x >= num_disparities) off by > N px or invalid\n\n");
  std::printf("%-14s %-34s %8s %7s %8s %7s %7s %7s\n", "frame", "pipeline", "ms", "fps", "speedup", "bad1%", "bad2%",
              "dens%");
  for (const auto& f : set) {
    // The full-size pair has ~4x the pixels and twice the range: fewer runs keep the bench short.
    const int n = f.name.find("1282") != std::string::npos ? std::max(1, frames / 5) : frames;
    const cv::Rect roi = eval_roi(f);
    cv::Mat peer_out;
    const double peer_ms = time_ms(n, [&] { peer_out = opencv_sgbm3way_wls(f.left, f.right, f.num_disparities, 3); });
    row(f.name.c_str(), "OpenCV SGBM_3WAY+WLS (peer)", peer_ms, peer_ms,
        mcl::stereo::bad_pixel_stats(peer_out, f.gt, roi));

    MatcherParams plain;
    plain.num_disparities = f.num_disparities;
    plain.wls = false;
    for (auto method : {mcl::stereo::MatchMethod::kSgbm, mcl::stereo::MatchMethod::kSgbm3way}) {
      plain.method = method;
      cv::Mat out;
      const double ms = time_ms(n, [&] { out = mcl::stereo::opencv_disparity(plain, f.left, f.right); });
      const std::string name =
          "OpenCV " + std::string(method == mcl::stereo::MatchMethod::kSgbm ? "SGBM" : "SGBM_3WAY") + " plain";
      row(f.name.c_str(), name.c_str(), ms, peer_ms, mcl::stereo::bad_pixel_stats(out, f.gt, roi));
    }

    struct Variant {
      const char* name;
      std::function<void(MatcherParams&)> edit;
    };
    const std::vector<Variant> variants = {
        {"ours default (3WAY half, WLS full)", [](MatcherParams&) {}},
        {"ours half, right view in parallel", [](MatcherParams& p) { p.parallel_views = true; }},
        {"ours half_right (left full-res)", [](MatcherParams& p) { p.scale = mcl::stereo::MatchScale::kHalfRight; }},
        {"ours half_right, right in parallel",
         [](MatcherParams& p) {
           p.scale = mcl::stereo::MatchScale::kHalfRight;
           p.parallel_views = true;
         }},
        {"ours full (tuned WLS)", [](MatcherParams& p) { p.scale = mcl::stereo::MatchScale::kFull; }},
        {"ours half, WLS 8000/1.5 (source's)",
         [](MatcherParams& p) {
           p.wls_lambda = 8000;
           p.wls_sigma = 1.5;
         }},
        {"ours half, BM 5x5",
         [](MatcherParams& p) {
           p.method = mcl::stereo::MatchMethod::kBm;
           p.block_size = 5;
         }},
    };
    for (const auto& v : variants) {
      MatcherParams p;
      p.num_disparities = f.num_disparities;
      v.edit(p);
      mcl::stereo::DisparityMatcher matcher(p);
      std::vector<mcl::stereo::StageTimes> stages;
      const double ms = time_ms(n, [&] { stages.push_back(matcher.compute(f.left, f.right).times); });
      row(f.name.c_str(), v.name, ms, peer_ms,
          mcl::stereo::bad_pixel_stats(matcher.compute(f.left, f.right).disparity, f.gt, roi));
      if (v.name == variants.front().name) {
        std::vector<double> ds, l, r, w, c;
        for (const auto& s : stages) {
          ds.push_back(s.downscale_ms);
          l.push_back(s.left_ms);
          r.push_back(s.right_ms);
          w.push_back(s.wls_ms);
          c.push_back(s.convert_ms);
        }
        std::printf(
            "%-14s   stages (median ms): downscale %.1f, left %.1f, right %.1f, wls %.1f, to-float+confidence %.1f\n",
            "", median(ds), median(l), median(r), median(w), median(c));
      }
    }
    std::printf("\n");
  }

  // Rectification: fixed-point maps (what Rectifier uses) against float maps, 640x480 with distortion.
  {
    auto calib = mcl::stereo::rectified_pair_calibration(640, 480, 500, 319.5, 239.5, 0.12, 319.5);
    for (auto* v : {&calib.left, &calib.right}) v->D = {-0.28, 0.07, 0.001, -0.0005, 0.0};
    mcl::stereo::Rectifier rect(calib);
    const cv::Mat l = set[2].left, r = set[2].right;
    cv::Mat lr, rr;
    const double fixed_ms = time_ms(frames * 3, [&] { rect.rectify(l, r, lr, rr); });
    cv::Mat m1, m2, n1, n2, K = (cv::Mat_<double>(3, 3) << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1);
    cv::initUndistortRectifyMap(K, cv::Mat(calib.left.D), cv::Mat(), K, l.size(), CV_32FC1, m1, m2);
    cv::initUndistortRectifyMap(K, cv::Mat(calib.right.D), cv::Mat(), K, l.size(), CV_32FC1, n1, n2);
    const double float_ms = time_ms(frames * 3, [&] {
      cv::remap(l, lr, m1, m2, cv::INTER_LINEAR);
      cv::remap(r, rr, n1, n2, cv::INTER_LINEAR);
    });
    std::printf("rectify both views 640x480: fixed-point maps %.2f ms, float maps %.2f ms (%.2fx)\n", fixed_ms,
                float_ms, float_ms / fixed_ms);
  }
  {
    mcl::stereo::MatcherParams p;
    p.num_disparities = 64;
    mcl::stereo::DisparityMatcher matcher(p);
    const auto& d = matcher.compute(set[2].left, set[2].right);
    const auto g = mcl::stereo::rectified_geometry(
        mcl::stereo::rectified_pair_calibration(640, 480, 500, 319.5, 239.5, 0.12, 319.5));
    mcl::stereo::AvoidanceGrid grid(g);
    const double ms = time_ms(frames * 3, [&] { (void)grid.update(d.disparity, d.valid_roi); });
    std::printf("avoidance grid 640x480: %.2f ms\n", ms);
  }
  return 0;
}
