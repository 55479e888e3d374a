// Cost of the simulated robot's stereo pair (sim_lab ~stereo): CPU-ms per rendered 640x480 pair at
// 1x1 and 2x2 rays per pixel, as a share of one core at 10 Hz, beside what the same run measures for
// the consumer (stereo_avoidance's default matcher on that pair) and for one fixed camera's render +
// JPEG encode; and what the supersampling buys: bad-pixel rates of the default matcher against the
// truth disparity (f * B / Z of the renderer's depth) on pairs rendered both ways.
//   bench_sim_stereo [--frames N]
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include "bench_common.hpp"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstring>
#include <functional>
#include <string>

namespace {

// CPU-ms per call of f, over n calls after a warm-up call.
double per_call(int n, const std::function<void(int)>& f) {
  f(0);
  return bench::cpu_ms_per_call(n, f);
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::max(1, std::atoi(argv[i + 1]));
  auto cfg = mcl::sim::LabParams::default_lab();
  cfg.stereo.supersampling = 1;
  const mcl::sim::Lab lab1(cfg, 1);
  cfg.stereo.supersampling = 2;
  const mcl::sim::Lab lab2(cfg, 1);
  const double period = 0.1;  // 10 Hz
  const double ss1_ms = per_call(frames, [&](int i) { lab1.render_stereo(i * period, false); });
  const double ss2_ms = per_call(frames, [&](int i) { lab2.render_stereo(i * period, false); });
  const double cam_ms = per_call(frames, [&](int i) { lab1.render_jpeg(0, i * period); });

  const auto f1 = lab1.render_stereo(1.0, true), f2 = lab2.render_stereo(1.0, true);
  const mcl::stereo::StereoCalibration calib{f1.left, f1.right};
  mcl::stereo::Rectifier rectifier(calib);
  mcl::stereo::MatcherParams p;
  p.num_disparities = 96;  // launch/sim_stereo.launch
  mcl::stereo::DisparityMatcher matcher(p);
  cv::Mat gl, gr;
  rectifier.rectify(f1.left_bgr, f1.right_bgr, gl, gr);
  const double match_ms = per_call(frames, [&](int) { matcher.compute(gl, gr); });

  cv::Mat truth(f1.left_depth_m.size(), CV_32F);
  const double fb = f1.left.K(0, 0) * cfg.stereo.baseline_m;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      const float z = f1.left_depth_m.at<float>(y, x);
      truth.at<float>(y, x) = std::isfinite(z) && z > 0 ? static_cast<float>(fb / z) : 0.0f;
    }
  auto quality = [&](const mcl::sim::StereoFrame& f) {
    rectifier.rectify(f.left_bgr, f.right_bgr, gl, gr);
    const auto& r = matcher.compute(gl, gr);
    return mcl::stereo::bad_pixel_stats(r.disparity, truth, r.valid_roi);
  };
  const auto q1 = quality(f1), q2 = quality(f2);

  std::printf("sim_stereo: %dx%d pair, baseline %.2f m, %d frames, CPU time (both cores count), shared machine\n",
              cfg.stereo.width, cfg.stereo.height, cfg.stereo.baseline_m, frames);
  std::printf("%-44s %12s %16s %9s\n", "step", "CPU-ms/pair", "core share @10Hz", "ratio");
  auto row = [&](const char* name, double ms) {
    std::printf("%-44s %12.1f %15.1f%% %8.2fx\n", name, ms, ms * 10.0 / 10.0, ms / ss1_ms);
  };
  row("render pair, 1x1 rays (sim_lab default)", ss1_ms);
  row("render pair, 2x2 rays (stereo_supersampling 2)", ss2_ms);
  row("consumer: default matcher, 96 disparities", match_ms);
  row("one fixed camera 1280x720 render + JPEG", cam_ms);
  std::printf(
      "default matcher vs truth (f*B/Z), valid ROI: 1x1 rays bad-1 %.1f%% bad-2 %.1f%% density %.1f%%; "
      "2x2 rays bad-1 %.1f%% bad-2 %.1f%% density %.1f%%\n",
      100 * q1.bad1, 100 * q1.bad2, 100 * q1.density, 100 * q2.bad1, 100 * q2.bad2, 100 * q2.density);
  return 0;
}
