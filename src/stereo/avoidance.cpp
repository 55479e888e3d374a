#include "multicam_localization/stereo/avoidance.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace mcl::stereo {

std::string AvoidanceParams::validate() const {
  std::string problems;
  auto check = [&](bool ok, const char* what) {
    if (!ok) problems += (problems.empty() ? "" : "; ") + std::string(what);
  };
  check(threat_distance_m > 0, "threat_distance_m must be positive");
  check(occupancy_threshold >= 0 && occupancy_threshold <= 1, "occupancy_threshold must be in [0, 1]");
  check(min_valid_fraction >= 0 && min_valid_fraction <= 1, "min_valid_fraction must be in [0, 1]");
  check(switch_margin >= 0 && switch_margin <= 1, "switch_margin must be in [0, 1]");
  check(nearest_percentile >= 0 && nearest_percentile < 1, "nearest_percentile must be in [0, 1)");
  check(std::isfinite(min_obstacle_height_m), "min_obstacle_height_m must be finite");
  return problems;
}

GroundPlane ground_plane_from_pose(const cv::Matx33d& R_g_rect, const cv::Vec3d& t_g_rect) {
  const cv::Matx33d should_be_identity = R_g_rect.t() * R_g_rect;
  if (cv::norm(should_be_identity - cv::Matx33d::eye(), cv::NORM_INF) > 1e-6 || cv::determinant(R_g_rect) < 0) {
    throw std::invalid_argument("ground_plane_from_pose: R_g_rect is not a rotation matrix");
  }
  // height = e_z . (R p + t) = (R^T e_z) . p + t_z
  GroundPlane g;
  g.normal = cv::Vec3d(R_g_rect(2, 0), R_g_rect(2, 1), R_g_rect(2, 2));
  g.offset_m = t_g_rect[2];
  return g;
}

GroundPlane ground_plane_from_camera_pose(const cv::Matx33d& R_g_camera, const cv::Vec3d& t_g_camera,
                                          const cv::Matx33d& R_rect_camera) {
  return ground_plane_from_pose(R_g_camera * R_rect_camera.t(), t_g_camera);
}

cv::Rect grid_cell(const cv::Rect& area, int index) {
  if (index < 0 || index > 8) throw std::invalid_argument("grid_cell: index must be 0..8");
  const int col = index % 3, row = index / 3;
  const int x0 = area.x + area.width * col / 3, x1 = area.x + area.width * (col + 1) / 3;
  const int y0 = area.y + area.height * row / 3, y1 = area.y + area.height * (row + 1) / 3;
  return cv::Rect(x0, y0, x1 - x0, y1 - y0);
}

double yaw_to_pixel(const RectifiedGeometry& g, double u) { return std::atan((u - g.cx) / g.fx); }
double pitch_to_pixel(const RectifiedGeometry& g, double v) { return std::atan((v - g.cy) / g.fy); }

AvoidanceGrid::AvoidanceGrid(const RectifiedGeometry& geometry, const AvoidanceParams& params) : geometry_(geometry) {
  if (!(geometry.fx > 0) || !(geometry.baseline_m > 0)) {
    throw std::invalid_argument("avoidance grid: the rectified geometry needs fx > 0 and a positive baseline");
  }
  set_params(params);
}

void AvoidanceGrid::set_params(const AvoidanceParams& params) {
  const std::string why = params.validate();
  if (!why.empty()) throw std::invalid_argument("avoidance grid: " + why);
  params_ = params;
}

AvoidanceResult AvoidanceGrid::update(const cv::Mat& disparity, cv::Rect area) {
  if (disparity.type() != CV_32F) throw std::invalid_argument("avoidance grid: disparity must be CV_32F pixels");
  const cv::Rect image(0, 0, disparity.cols, disparity.rows);
  if (area.area() == 0) area = image;
  area &= image;
  if (area.width < 3 || area.height < 3)
    throw std::invalid_argument("avoidance grid: the grid area is smaller than 3x3 pixels");
  AvoidanceResult r;
  r.threat_distance_m = params_.threat_distance_m;
  for (int i = 0; i < 9; ++i) {
    r.cells[i] = grid_cell(area, i);
    measure_cell(disparity, i, r);
  }
  choose_cell(r);
  return r;
}

void AvoidanceGrid::measure_cell(const cv::Mat& disparity, int i, AvoidanceResult& r) {
  // Compare in disparity space: no division per pixel.
  const double offset = geometry_.disparity_offset_px();
  const float threat_disparity = static_cast<float>(geometry_.disparity_px(params_.threat_distance_m));
  const double fb = geometry_.fx * geometry_.baseline_m;
  const cv::Rect cell = r.cells[i];
  long valid = 0, near = 0, ground = 0;
  // Disparities in 1/16 px bins (SGBM's own resolution) up to kMaxBin; larger ones share the last bin.
  constexpr int kMaxBin = 16 * 512;
  histogram_.assign(kMaxBin + 1, 0);
  for (int y = cell.y; y < cell.y + cell.height; ++y) {
    const float* d = disparity.ptr<float>(y);
    // Height above the floor of pixel (x, y) at depth Z: Z * (n . ray(x, y)) + offset, with
    // n . ray linear in x: row_a + row_b * x.
    const double row_a = ground_ ? ground_->normal[1] * (y - geometry_.cy) / geometry_.fy + ground_->normal[2] -
                                       ground_->normal[0] * geometry_.cx / geometry_.fx
                                 : 0.0;
    const double row_b = ground_ ? ground_->normal[0] / geometry_.fx : 0.0;
    for (int x = cell.x; x < cell.x + cell.width; ++x) {
      const float v = d[x];
      if (!std::isfinite(v)) continue;  // NaN / inf: no measurement
      ++valid;
      if (ground_ && v > offset) {
        const double z = fb / (v - offset);
        if (z * (row_a + row_b * x) + ground_->offset_m < params_.min_obstacle_height_m) {
          ++ground;
          continue;
        }
      }
      near += v > threat_disparity;
      const int bin = v <= 0 ? 0 : std::min(kMaxBin, static_cast<int>(v * 16.0f));
      ++histogram_[bin];
    }
  }
  float max_d = -std::numeric_limits<float>::infinity();
  if (valid) {
    // Walk down from the largest disparity until the allowed share of near outliers is used up.
    const long allowed = static_cast<long>(params_.nearest_percentile * valid);
    long seen = 0;
    for (int bin = kMaxBin; bin >= 0; --bin) {
      seen += histogram_[bin];
      if (seen > allowed) {
        max_d = bin / 16.0f;
        break;
      }
    }
  }
  const long total = static_cast<long>(cell.area());
  r.valid_fraction[i] = static_cast<float>(valid) / static_cast<float>(total);
  r.occupancy[i] = valid ? static_cast<float>(near) / static_cast<float>(valid) : 0.0f;
  r.ground_fraction[i] = valid ? static_cast<float>(ground) / static_cast<float>(valid) : 0.0f;
  r.nearest_m[i] =
      valid && max_d > offset ? static_cast<float>(geometry_.depth_m(max_d)) : std::numeric_limits<float>::infinity();
  if (r.valid_fraction[i] >= params_.min_valid_fraction && r.occupancy[i] > params_.occupancy_threshold)
    r.threat = true;
}

void AvoidanceGrid::choose_cell(AvoidanceResult& r) {
  // Least occupied known cell; ties go to the cell nearest the centre (the smallest manoeuvre).
  auto known = [&](int i) { return r.valid_fraction[i] >= params_.min_valid_fraction; };
  auto centre_distance = [](int i) { return std::abs(i % 3 - 1) + std::abs(i / 3 - 1); };
  int best = -1;
  for (int i : {4, 1, 3, 5, 7, 0, 2, 6, 8}) {  // centre first, then by distance from it
    if (!known(i)) continue;
    if (best < 0 || r.occupancy[i] < r.occupancy[best] ||
        (r.occupancy[i] == r.occupancy[best] && centre_distance(i) < centre_distance(best))) {
      best = i;
    }
  }
  if (best < 0) {
    // Nothing known (blind): keep going straight, and say it is a threat.
    best = 4;
    r.threat = true;
  } else if (previous_cell_ >= 0 && known(previous_cell_) &&
             r.occupancy[previous_cell_] - r.occupancy[best] < params_.switch_margin) {
    best = previous_cell_;
  }
  previous_cell_ = best;
  r.chosen_cell = best;
  const cv::Rect c = r.cells[best];
  // Centre of the pixel rectangle [x0, x1) in pixel-centre coordinates.
  r.yaw_rad = yaw_to_pixel(geometry_, c.x + (c.width - 1) / 2.0);
  r.pitch_rad = pitch_to_pixel(geometry_, c.y + (c.height - 1) / 2.0);
}

cv::Mat draw_avoidance(const cv::Mat& disparity, const AvoidanceResult& result, float max_disparity_px) {
  if (disparity.type() != CV_32F) throw std::invalid_argument("draw_avoidance: disparity must be CV_32F");
  cv::Mat grey(disparity.size(), CV_8U), invalid(disparity.size(), CV_8U);
  const float scale = max_disparity_px > 0 ? 255.0f / max_disparity_px : 1.0f;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    uchar* g = grey.ptr<uchar>(y);
    uchar* bad = invalid.ptr<uchar>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      bad[x] = std::isfinite(d[x]) ? 0 : 255;
      g[x] = bad[x] ? 0 : cv::saturate_cast<uchar>(d[x] * scale);
    }
  }
  cv::Mat out;
  cv::applyColorMap(grey, out, cv::COLORMAP_JET);
  out.setTo(cv::Scalar::all(0), invalid);  // NaN / inf -> black
  for (int i = 0; i < 9; ++i) {
    const cv::Rect& c = result.cells[i];
    if (c.area() == 0) continue;
    cv::rectangle(out, c, cv::Scalar(255, 255, 255), 1);
    char text[32];
    std::snprintf(text, sizeof(text), "%.0f%%", 100.0 * result.occupancy[i]);
    cv::putText(out, text, c.tl() + cv::Point(4, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1);
  }
  const cv::Rect& chosen = result.cells[result.chosen_cell];
  cv::rectangle(out, chosen, result.threat ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 0), 3);
  cv::circle(out, (chosen.tl() + chosen.br()) / 2, 5, cv::Scalar(255, 255, 255), -1);
  return out;
}

}  // namespace mcl::stereo
