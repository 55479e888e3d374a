// Cost of the simulated lab's cameras: render + JPEG encode of 4 x 1280x720 at 10 fps, in CPU-ms
// per frame and as a share of one core, beside peers measured in the same run on the same frames:
// cv::imencode (OpenCV's libjpeg) at the same quality, and a plain cv::remap of a 1280x720 BGR
// frame (what the cheapest remap-per-frame renderer would pay before drawing anything).
#include "multicam_localization/sim/lab.hpp"

#include "bench_common.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <vector>

namespace {

constexpr auto& per_call = bench::cpu_ms_per_call;  // CPU-ms per call of f, over n calls

}  // namespace

int main() {
  const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 1);
  cv::setNumThreads(1);  // after the (parallel) static pre-render: CPU time is then one core's work
  const int cams = lab.num_cameras();
  const double fps = 10.0;
  const int sets = 20;  // 2 s of video for every camera
  const int n = sets * cams;
  const int quality = lab.config().render.jpeg_quality;

  std::vector<cv::Mat> frames(static_cast<size_t>(n));
  size_t jpeg_bytes = 0;
  for (int i = 0; i < n; ++i) frames[static_cast<size_t>(i)] = lab.render(i % cams, (i / cams) / fps);  // also warms up
  const double render_ms = per_call(n, [&](int i) { cv::Mat frame = lab.render(i % cams, (i / cams) / fps); });
  const double encode_ms =
      per_call(n, [&](int i) { jpeg_bytes += lab.encode_jpeg(frames[static_cast<size_t>(i)]).size(); });
  const double both_ms = per_call(n, [&](int i) { lab.render_jpeg(i % cams, (i / cams) / fps); });
  std::vector<uint8_t> buf;
  const double imencode_ms = per_call(n, [&](int i) {
    cv::imencode(".jpg", frames[static_cast<size_t>(i)], buf, {cv::IMWRITE_JPEG_QUALITY, quality});
  });
  cv::Mat mapx(720, 1280, CV_32F), mapy(720, 1280, CV_32F), remapped;
  for (int v = 0; v < 720; ++v) {
    for (int u = 0; u < 1280; ++u) {
      mapx.at<float>(v, u) = static_cast<float>(u * 0.97 + 10.0);
      mapy.at<float>(v, u) = static_cast<float>(v * 0.97 + 5.0);
    }
  }
  const double remap_ms =
      per_call(n, [&](int i) { cv::remap(frames[static_cast<size_t>(i)], remapped, mapx, mapy, cv::INTER_LINEAR); });

  const double per_second = cams * fps;  // frames per second over all cameras
  std::printf("sim_render: %d cameras 1280x720 at %.0f fps, JPEG quality %d, %d frames, mean JPEG %.1f kB\n", cams, fps,
              quality, n, jpeg_bytes / 1e3 / n);
  std::printf("%-34s %12s %17s %9s\n", "step", "CPU-ms/frame", "core share @40/s", "ratio");
  auto row = [&](const char* name, double ms) {
    std::printf("%-34s %12.2f %16.1f%% %8.2fx\n", name, ms, ms * per_second / 10.0, ms / both_ms);
  };
  row("render + encode (sim)", both_ms);
  row("  render only (robot, noise)", render_ms);
  row("  encode only (TurboJPEG)", encode_ms);
  row("peer: cv::imencode, same frames", imencode_ms);
  row("peer: cv::remap 1280x720 BGR", remap_ms);
  std::printf(
      "the sim's 4 cameras at 10 fps use %.2f of one core (target < 1.0); ratios are against the sim's render + "
      "encode\n",
      both_ms * per_second / 1000.0);
  return 0;
}
