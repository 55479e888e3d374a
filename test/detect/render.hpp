// Small exact renderers for the detector tests: anti-aliased shapes by supersampling, so the truth
// (centroid, corners) is known in closed form.
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <functional>

namespace mcl::detect::test {

// Blends `colour` into `img` with the coverage of the shape given by `inside(x, y)` (continuous
// image coordinates, pixel centres at integers), estimated with ss x ss samples per pixel, over the
// pixel box [x0, x1) x [y0, y1).
inline void paint(cv::Mat& img, const std::function<bool(double, double)>& inside, cv::Vec3b colour, int x0, int y0,
                  int x1, int y1, int ss = 8) {
  x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, img.cols), y1 = std::min(y1, img.rows);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      int hits = 0;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) hits += inside(x - 0.5 + (i + 0.5) / ss, y - 0.5 + (j + 0.5) / ss);
      if (!hits) continue;
      const double a = static_cast<double>(hits) / (ss * ss);
      cv::Vec3b& p = img.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) p[c] = cv::saturate_cast<uchar>((1 - a) * p[c] + a * colour[c]);
    }
}

inline void paint_disc(cv::Mat& img, double cx, double cy, double r, cv::Vec3b colour) {
  paint(
      img, [&](double x, double y) { return (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r; }, colour,
      static_cast<int>(std::floor(cx - r - 1)), static_cast<int>(std::floor(cy - r - 1)),
      static_cast<int>(std::ceil(cx + r + 2)), static_cast<int>(std::ceil(cy + r + 2)));
}

inline void paint_ellipse(cv::Mat& img, double cx, double cy, double a, double b, double angle_rad, cv::Vec3b colour) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  const double m = std::max(a, b);
  paint(
      img,
      [&](double x, double y) {
        const double u = c * (x - cx) + s * (y - cy), v = -s * (x - cx) + c * (y - cy);
        return (u * u) / (a * a) + (v * v) / (b * b) <= 1.0;
      },
      colour, static_cast<int>(cx - m - 2), static_cast<int>(cy - m - 2), static_cast<int>(cx + m + 3),
      static_cast<int>(cy + m + 3));
}

inline void paint_square(cv::Mat& img, double cx, double cy, double half, cv::Vec3b colour) {
  paint(
      img, [&](double x, double y) { return std::abs(x - cx) <= half && std::abs(y - cy) <= half; }, colour,
      static_cast<int>(cx - half - 2), static_cast<int>(cy - half - 2), static_cast<int>(cx + half + 3),
      static_cast<int>(cy + half + 3));
}

// A checkerboard with cols x rows inner corners ((cols+1) x (rows+1) squares, one square of white
// margin) seen through the homography H from board units (one square = 1; inner corner (i, j) at
// (i + 1, j + 1); square (0, 0) black) to image pixels, on a grey background; ss x ss samples/pixel.
inline cv::Mat render_checkerboard(cv::Size size, int cols, int rows, const cv::Matx33d& H, int ss = 4) {
  cv::Mat img(size, CV_8UC3);
  const cv::Matx33d Hinv = H.inv();
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      double sum = 0;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) {
          const cv::Vec3d b = Hinv * cv::Vec3d(x - 0.5 + (i + 0.5) / ss, y - 0.5 + (j + 0.5) / ss, 1.0);
          const double u = b[0] / b[2], v = b[1] / b[2];
          if (b[2] <= 0 || u < -1 || v < -1 || u > cols + 2 || v > rows + 2)
            sum += 150;
          else if (u < 0 || v < 0 || u > cols + 1 || v > rows + 1)
            sum += 235;
          else
            sum += ((static_cast<int>(std::floor(u)) + static_cast<int>(std::floor(v))) & 1) ? 235 : 20;
        }
      const uchar g = cv::saturate_cast<uchar>(sum / (ss * ss));
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(g, g, g);
    }
  return img;
}

}  // namespace mcl::detect::test
