// Rendered scenes of many small tag36h11 tags (anti-aliased by supersampling) with their exact
// centres and corners, for the small-tag recall test and benchmark.
#pragma once

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <vector>

namespace mcl::detect::test {

struct RenderedTag {
  int id = 0;
  Eigen::Vector2d centre;
  std::vector<Eigen::Vector2d> corners;  // the black square's corners (any order)
};

struct SmallTagScene {
  cv::Mat grey;
  std::vector<RenderedTag> tags;
};

// cols x rows tags of black-square side uniform in [min_side_px, max_side_px], random in-plane
// rotation, on a 1280x720 textured grey background (blurred noise, the texture a decimated quad
// search trips on) with sensor noise; pixel centres at integers. Seeded.
inline SmallTagScene render_small_tags(double min_side_px, double max_side_px, unsigned seed, int cols = 9,
                                       int rows = 5) {
  SmallTagScene scene;
  cv::Mat g(720, 1280, CV_8U);
  cv::RNG cvrng(seed);
  cvrng.fill(g, cv::RNG::NORMAL, 140, 12);
  cv::GaussianBlur(g, g, cv::Size(0, 0), 3);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  apriltag_family_t* family = tag36h11_create();
  const int ss = 4;
  for (int gy = 0; gy < rows; ++gy)
    for (int gx = 0; gx < cols; ++gx) {
      const int id = static_cast<int>(scene.tags.size());
      const double s = min_side_px + (max_side_px - min_side_px) * U(rng);
      const double cx = (gx + 0.5) * g.cols / cols + 20 * (U(rng) - 0.5);
      const double cy = (gy + 0.5) * g.rows / rows + 20 * (U(rng) - 0.5);
      const double a = U(rng) * 2 * M_PI, ca = std::cos(a), sa = std::sin(a);
      image_u8_t* bitmap = apriltag_to_image(family, id);
      const int n = bitmap->width;  // 10: the black square is cells 1..8
      const double cell = s / 8, reach = 0.75 * s;
      for (int y = std::max(0, static_cast<int>(cy - reach)); y < std::min(g.rows, static_cast<int>(cy + reach) + 2);
           ++y)
        for (int x = std::max(0, static_cast<int>(cx - reach)); x < std::min(g.cols, static_cast<int>(cx + reach) + 2);
             ++x) {
          double sum = 0;
          for (int j = 0; j < ss; ++j)
            for (int i = 0; i < ss; ++i) {
              const double dx = x - 0.5 + (i + 0.5) / ss - cx, dy = y - 0.5 + (j + 0.5) / ss - cy;
              const double u = ca * dx + sa * dy, v = -sa * dx + ca * dy;
              const int c = static_cast<int>(std::floor(u / cell + n / 2.0)),
                        r = static_cast<int>(std::floor(v / cell + n / 2.0));
              if (c < 0 || r < 0 || c >= n || r >= n)
                sum += g.at<uchar>(y, x);
              else
                sum += bitmap->buf[r * bitmap->stride + c] > 127 ? 225 : 30;
            }
          g.at<uchar>(y, x) = cv::saturate_cast<uchar>(sum / (ss * ss));
        }
      free(bitmap->buf);  // image_u8_destroy is not exported by Debian's libapriltag
      free(bitmap);
      RenderedTag t;
      t.id = id;
      t.centre = Eigen::Vector2d(cx, cy);
      for (auto [u, v] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}}) {
        u *= s / 2, v *= s / 2;
        t.corners.emplace_back(cx + ca * u - sa * v, cy + sa * u + ca * v);
      }
      scene.tags.push_back(t);
    }
  tag36h11_destroy(family);
  cv::Mat noise(g.size(), CV_16S), g16;
  cvrng.fill(noise, cv::RNG::NORMAL, 0, 3);
  g.convertTo(g16, CV_16S);
  g16 += noise;
  g16.convertTo(scene.grey, CV_8U);
  return scene;
}

}  // namespace mcl::detect::test
