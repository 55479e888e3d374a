#include "multicam_localization/detect/draw.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

namespace mcl::detect {

namespace {
cv::Point2f pt(const Eigen::Vector2d& p) { return {static_cast<float>(p.x()), static_cast<float>(p.y())}; }
const cv::Scalar kPalette[] = {{0, 255, 255}, {255, 0, 255}, {255, 255, 0},
                               {0, 128, 255}, {255, 128, 0}, {128, 255, 0}};
}  // namespace

void draw_observations(cv::Mat& image, const ObservationSet& set) {
  if (image.type() != CV_8UC3) throw std::invalid_argument("draw_observations: expected a BGR image (CV_8UC3)");
  const int thickness = std::max(1, image.cols / 640);
  if (set.detector == "checkerboard") {
    for (size_t i = 0; i + 1 < set.observations.size(); ++i)
      cv::line(image, pt(set.observations[i].pixel), pt(set.observations[i + 1].pixel),
               kPalette[(i / std::max(1, set.board_cols)) % 6], thickness, cv::LINE_AA);
    if (!set.observations.empty())
      cv::circle(image, pt(set.observations[0].pixel), 6 * thickness, {0, 0, 255}, thickness, cv::LINE_AA);
    return;
  }
  for (const auto& o : set.observations) {
    const cv::Scalar colour = kPalette[(o.label % 6 + 6) % 6];
    const cv::Point2f c = pt(o.pixel);
    if (o.corners.size() == 4) {
      for (int k = 0; k < 4; ++k)
        cv::line(image, pt(o.corners[k]), pt(o.corners[(k + 1) % 4]), colour, thickness, cv::LINE_AA);
      cv::circle(image, pt(o.corners[0]), 4 * thickness, {0, 0, 255}, cv::FILLED, cv::LINE_AA);
    } else {
      const double r = o.area_px2 > 0 ? std::sqrt(o.area_px2 / M_PI) : 5.0;
      cv::circle(image, c, static_cast<int>(std::lround(r)) + 2, colour, thickness, cv::LINE_AA);
    }
    cv::drawMarker(image, c, colour, cv::MARKER_CROSS, 8 * thickness, thickness);
    const std::string text = (o.class_name.empty() ? "" : o.class_name + ":") + std::to_string(o.label);
    cv::putText(image, text, c + cv::Point2f(6.f * thickness, -6.f * thickness), cv::FONT_HERSHEY_SIMPLEX,
                0.4 * thickness, colour, thickness, cv::LINE_AA);
  }
}

}  // namespace mcl::detect
