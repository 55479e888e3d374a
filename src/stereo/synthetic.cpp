#include "multicam_localization/stereo/synthetic.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

namespace mcl::stereo {
namespace {

// A texture tile sampled by surface coordinates (metres): random blobs of a few sizes, so every
// scale from ~2 px to ~20 px has contrast at the depths tests use.
class SurfaceTexture {
 public:
  explicit SurfaceTexture(unsigned seed) {
    cv::RNG rng(seed);
    tile_ = cv::Mat::zeros(kSize, kSize, CV_32F);
    for (int octave = 0; octave < 4; ++octave) {
      const int cell = 2 << octave;  // 2, 4, 8, 16 texels
      cv::Mat coarse(kSize / cell, kSize / cell, CV_32F);
      rng.fill(coarse, cv::RNG::UNIFORM, -1.0, 1.0);
      cv::Mat up;
      cv::resize(coarse, up, tile_.size(), 0, 0, cv::INTER_CUBIC);
      tile_ += up * (1.0 / (1 + octave));
    }
    cv::normalize(tile_, tile_, 20, 235, cv::NORM_MINMAX);
  }
  // Bilinear lookup, wrapping around the tile. texels_per_m sets the texture's physical scale.
  float sample(double x_m, double y_m, int surface) const {
    const double tx = x_m * kTexelsPerM + 97.0 * surface, ty = y_m * kTexelsPerM + 61.0 * surface;
    const double fx = std::floor(tx), fy = std::floor(ty);
    const double ax = tx - fx, ay = ty - fy;
    auto at = [&](long x, long y) {
      return tile_.at<float>(static_cast<int>(((y % kSize) + kSize) % kSize),
                             static_cast<int>(((x % kSize) + kSize) % kSize));
    };
    const long x0 = static_cast<long>(fx), y0 = static_cast<long>(fy);
    return static_cast<float>((1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
                              ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1)));
  }

 private:
  static constexpr int kSize = 512;
  static constexpr double kTexelsPerM = 400.0;  // 2.5 mm texels
  cv::Mat tile_;
};

}  // namespace

SyntheticPair render_synthetic_pair(const RectifiedGeometry& g, const std::vector<SyntheticRectangle>& scene,
                                    unsigned seed) {
  if (!(g.baseline_m > 0) || !(g.fx > 0) || g.width <= 0 || g.height <= 0) {
    throw std::invalid_argument("render_synthetic_pair: geometry needs a size, fx > 0 and a positive baseline");
  }
  const SurfaceTexture texture(seed);
  SyntheticPair pair;
  pair.left.create(g.height, g.width, CV_8UC1);
  pair.right.create(g.height, g.width, CV_8UC1);
  pair.disparity = cv::Mat::zeros(g.height, g.width, CV_32F);
  pair.depth = cv::Mat::zeros(g.height, g.width, CV_32F);
  // View 0: the left camera at x = 0; view 1: the right camera at x = baseline, principal point cx_right.
  for (int view = 0; view < 2; ++view) {
    const double cam_x = view == 0 ? 0.0 : g.baseline_m;
    const double cx = view == 0 ? g.cx : g.cx_right;
    cv::Mat& img = view == 0 ? pair.left : pair.right;
    for (int v = 0; v < g.height; ++v) {
      for (int u = 0; u < g.width; ++u) {
        // Supersample 2x2 so edges are anti-aliased like a real sensor's.
        double sum = 0;
        int hits = 0;
        for (int s = 0; s < 4; ++s) {
          const double du = (s % 2) * 0.5 - 0.25, dv = (s / 2) * 0.5 - 0.25;
          const double rx = (u + du - cx) / g.fx, ry = (v + dv - g.cy) / g.fy;
          double best_z = 0;
          int best = -1;
          for (size_t i = 0; i < scene.size(); ++i) {
            const auto& r = scene[i];
            const double x = cam_x + rx * r.z_m, y = ry * r.z_m;
            if (x < r.x_min_m || x > r.x_max_m || y < r.y_min_m || y > r.y_max_m) continue;
            if (best < 0 || r.z_m < best_z) {
              best = static_cast<int>(i);
              best_z = r.z_m;
            }
          }
          if (best < 0) continue;
          ++hits;
          sum += texture.sample(cam_x + rx * best_z, ry * best_z, best);
        }
        img.at<uchar>(v, u) = cv::saturate_cast<uchar>(hits ? sum / hits : 0.0);
        if (view == 0) {
          // Ground truth at the pixel centre.
          const double rx = (u - cx) / g.fx, ry = (v - g.cy) / g.fy;
          double best_z = 0;
          for (const auto& r : scene) {
            const double x = rx * r.z_m, y = ry * r.z_m;
            if (x < r.x_min_m || x > r.x_max_m || y < r.y_min_m || y > r.y_max_m) continue;
            if (best_z == 0 || r.z_m < best_z) best_z = r.z_m;
          }
          if (best_z > 0) {
            pair.depth.at<float>(v, u) = static_cast<float>(best_z);
            pair.disparity.at<float>(v, u) = static_cast<float>(g.disparity_px(best_z));
          }
        }
      }
    }
  }
  return pair;
}

}  // namespace mcl::stereo
