#include "multicam_localization/sim/waved_board.hpp"

#include "sim_random.hpp"

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace mcl::sim {
namespace {

float sample(const cv::Mat& tex, double x, double y) {
  if (x < 0 || y < 0 || x > tex.cols - 1 || y > tex.rows - 1) return -1.f;
  const int ix = std::min(static_cast<int>(x), tex.cols - 2), iy = std::min(static_cast<int>(y), tex.rows - 2);
  const float fx = static_cast<float>(x - ix), fy = static_cast<float>(y - iy);
  const float* r0 = tex.ptr<float>(iy);
  const float* r1 = tex.ptr<float>(iy + 1);
  return (1 - fy) * ((1 - fx) * r0[ix] + fx * r0[ix + 1]) + fy * ((1 - fx) * r1[ix] + fx * r1[ix + 1]);
}

}  // namespace

WavedBoard::WavedBoard(const Lab& lab, WavedBoardParams config)
    : lab_(lab), config_(std::move(config)), target_(calib::TargetSpec::parse(config_.target)) {
  if (config_.supersampling < 1 || config_.supersampling > 8)
    throw std::invalid_argument("waved board: supersampling must be 1..8");
  margin_px_ = static_cast<int>(std::ceil(0.02 * config_.px_per_m));  // 2 cm of plain border
  cv::Mat tex8 = calib::render_target(target_, config_.px_per_m, margin_px_);
  cv::Mat level;
  tex8.convertTo(level, CV_32F, 1.0 / 255.0);
  texture_levels_.push_back(level);
  while (std::min(level.cols, level.rows) > 16) {
    cv::resize(level, level, cv::Size(level.cols / 2, level.rows / 2), 0, 0, cv::INTER_AREA);
    texture_levels_.push_back(level);
  }
  for (int c = 0; c < lab.num_cameras(); ++c) {
    const auto& cal = lab.calibration(c);
    std::vector<cv::Point2f> px;
    px.reserve(static_cast<size_t>(cal.width) * cal.height);
    for (int v = 0; v < cal.height; ++v)
      for (int u = 0; u < cal.width; ++u) px.emplace_back(static_cast<float>(u), static_cast<float>(v));
    cv::Matx33d K;
    cv::eigen2cv(cal.K, K);
    std::vector<cv::Point2f> xy;
    cv::undistortPoints(px, xy, K, cal.D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 1e-10));
    rays_.push_back(cv::Mat(xy, true).reshape(2, cal.height));
  }
}

geometry::Transform WavedBoard::T_map_board(double t) const {
  const auto& c = config_;
  const Eigen::Vector2d centre = lab_.config().floor_centre();
  const double w = 2 * M_PI / c.path_period_s;
  // A figure-of-eight-like loop at person height around the room centre.
  const Eigen::Vector3d p(centre.x() + c.path_radius_m * std::sin(w * t),
                          centre.y() + 0.8 * c.path_radius_m * std::sin(2 * w * t + 0.7),
                          c.height_m + c.height_swing_m * std::sin(2 * M_PI * t / 7.3));
  // Facing: the printed side turns through every direction; tilted back and forth.
  const double yaw = 2 * M_PI * t / c.turn_period_s;
  const double tilt = c.tilt_deg * M_PI / 180.0;
  const double pitch = tilt * std::sin(2 * M_PI * t / 5.1), roll = tilt * 0.6 * std::sin(2 * M_PI * t / 3.7 + 1.0);
  // Printed side facing +x of the carrier frame (horizontal facing direction at yaw), board upright.
  const Eigen::Vector3d facing(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d R;                                            // columns: board x, y, z in map
  const Eigen::Vector3d right = up.cross(facing).normalized();  // board x to the right of a viewer facing the print
  if (target_.kind == calib::TargetKind::aprilgrid) {
    R.col(0) = right, R.col(1) = up, R.col(2) = facing;  // y up, z out of the printed side
  } else {
    R.col(0) = right, R.col(1) = -up, R.col(2) = -facing;  // y down the print, z into the board
  }
  const Eigen::Matrix3d wave = (Eigen::AngleAxisd(pitch, right) * Eigen::AngleAxisd(roll, facing)).toRotationMatrix();
  R = wave * R;
  // Centre the printed board on p.
  const cv::Size2d size = target_.board_size_m();
  const auto o = target_.texture_m({0, 0, 0}), ex = target_.texture_m({1, 0, 0}), ey = target_.texture_m({0, 1, 0});
  // Board point at the texture centre: solve texture_m(q) = size / 2 (texture_m is affine).
  const Eigen::Matrix2d A = (Eigen::Matrix2d() << ex.x - o.x, ey.x - o.x, ex.y - o.y, ey.y - o.y).finished();
  const Eigen::Vector2d q = A.inverse() * Eigen::Vector2d(size.width / 2 - o.x, size.height / 2 - o.y);
  geometry::Transform T = geometry::Transform::Identity();
  T.linear() = R;
  T.translation() = p - R * Eigen::Vector3d(q.x(), q.y(), 0.0);
  return T;
}

void WavedBoard::draw(int camera, double t, cv::Mat& bgr) const {
  const auto& cal = lab_.calibration(camera);
  const geometry::Transform T_map_camera = lab_.T_map_camera(camera);
  const geometry::Transform T_camera_board = T_map_camera.inverse() * T_map_board(t);
  const cv::Size2d size = target_.board_size_m();
  const double ppm = config_.px_per_m;
  // The texture's outer rectangle in board coordinates (inverse of the affine texture_m).
  const auto o = target_.texture_m({0, 0, 0}), ex = target_.texture_m({1, 0, 0}), ey = target_.texture_m({0, 1, 0});
  const Eigen::Matrix2d A = (Eigen::Matrix2d() << ex.x - o.x, ey.x - o.x, ex.y - o.y, ey.y - o.y).finished();
  const Eigen::Matrix2d Ainv = A.inverse();
  const double margin_m = margin_px_ / ppm;
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d tex((k & 1) ? size.width + margin_m : -margin_m,
                              (k & 2) ? size.height + margin_m : -margin_m);
    const Eigen::Vector2d b = Ainv * (tex - Eigen::Vector2d(o.x, o.y));
    const Eigen::Vector3d p_camera = T_camera_board * Eigen::Vector3d(b.x(), b.y(), 0.0);
    if (p_camera.z() < 0.1) return;  // a board this close to or behind the camera: not drawn
    const auto uv = lab_.project(camera, T_map_camera * p_camera);
    if (!uv) return;
    u0 = std::min(u0, uv->x()), u1 = std::max(u1, uv->x()), v0 = std::min(v0, uv->y()), v1 = std::max(v1, uv->y());
  }
  const int bu0 = std::max(0, static_cast<int>(std::floor(u0)) - 3),
            bv0 = std::max(0, static_cast<int>(std::floor(v0)) - 3);
  const int bu1 = std::min(cal.width - 1, static_cast<int>(std::ceil(u1)) + 3),
            bv1 = std::min(cal.height - 1, static_cast<int>(std::ceil(v1)) + 3);
  if (bu0 > bu1 || bv0 > bv1) return;
  // Plane in the camera frame: n . p = d.
  const Eigen::Vector3d n = T_camera_board.linear().col(2);
  const double d = n.dot(T_camera_board.translation());
  const bool printed_side_z_in = target_.kind != calib::TargetKind::aprilgrid;
  // The camera (origin) on the printed side: for z into the board the origin is at -z (d > 0).
  const bool front = printed_side_z_in ? d > 0 : d < 0;
  // Texture level: about one texel per sample.
  const double image_px_per_m = std::hypot(u1 - u0, v1 - v0) / std::hypot(size.width, size.height);
  int level = 0;
  while (level + 1 < static_cast<int>(texture_levels_.size()) &&
         ppm / (1 << (level + 1)) >= image_px_per_m * config_.supersampling)
    ++level;
  const cv::Mat& tex = texture_levels_[level];
  const double scale = 1.0 / (1 << level);
  const Eigen::Matrix3d R_bc = T_camera_board.linear().transpose();
  const Eigen::Vector3d t_bc = -R_bc * T_camera_board.translation();
  const cv::Mat& depth = lab_.static_depth(camera);
  const cv::Mat& rays = rays_[camera];
  const int S = config_.supersampling;
  const double noise = lab_.config().render.noise_sigma;
  const uint64_t t_us = static_cast<uint64_t>(std::llround(t * 1e6));
  for (int v = bv0; v <= bv1; ++v) {
    cv::Vec3b* row = bgr.ptr<cv::Vec3b>(v);
    for (int u = bu0; u <= bu1; ++u) {
      double acc = 0;
      int hits = 0;
      const float zs = depth.at<float>(v, u);
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) {
          const double su = u + (i + 0.5) / S - 0.5, sv = v + (j + 0.5) / S - 0.5;
          // Bilinear ray between pixel centres.
          const double cu = std::clamp(su, 0.0, cal.width - 1.001), cv_ = std::clamp(sv, 0.0, cal.height - 1.001);
          const int iu = static_cast<int>(cu), iv = static_cast<int>(cv_);
          const double fu = cu - iu, fv = cv_ - iv;
          const cv::Vec2f r00 = rays.at<cv::Vec2f>(iv, iu), r01 = rays.at<cv::Vec2f>(iv, iu + 1);
          const cv::Vec2f r10 = rays.at<cv::Vec2f>(iv + 1, iu), r11 = rays.at<cv::Vec2f>(iv + 1, iu + 1);
          const double x = (1 - fv) * ((1 - fu) * r00[0] + fu * r01[0]) + fv * ((1 - fu) * r10[0] + fu * r11[0]);
          const double y = (1 - fv) * ((1 - fu) * r00[1] + fu * r01[1]) + fv * ((1 - fu) * r10[1] + fu * r11[1]);
          const Eigen::Vector3d ray(x, y, 1.0);
          const double denom = n.dot(ray);
          if (std::abs(denom) < 1e-12) continue;
          const double s = d / denom;  // z-depth of the hit
          if (s <= 0 || s >= zs) continue;
          const Eigen::Vector3d b = R_bc * (s * ray) + t_bc;
          const Eigen::Vector2d texm = A * Eigen::Vector2d(b.x(), b.y()) + Eigen::Vector2d(o.x, o.y);
          const double tx = ((margin_px_ + texm.x() * ppm - 0.5) + 0.5) * scale - 0.5;
          const double ty = ((margin_px_ + texm.y() * ppm - 0.5) + 0.5) * scale - 0.5;
          const float value = sample(tex, tx, ty);
          if (value < 0) continue;
          acc += front ? config_.ink + (config_.paper - config_.ink) * value : 0.6 * config_.paper;
          ++hits;
        }
      if (!hits) continue;
      const int total = S * S;
      cv::Vec3b& p = row[u];
      const double n_add = noise > 0
                               ? noise * detail::gaussian(lab_.seed(), 0x77u ^ static_cast<uint64_t>(camera), t_us,
                                                          static_cast<uint64_t>(v) * 4096u + static_cast<uint64_t>(u))
                               : 0.0;
      for (int ch = 0; ch < 3; ++ch)
        p[ch] = cv::saturate_cast<uchar>((acc + (total - hits) * p[ch]) / total + n_add * hits / total);
    }
  }
}

}  // namespace mcl::sim
