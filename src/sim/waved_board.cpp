#include "multicam_localization/sim/waved_board.hpp"

#include "sim_random.hpp"

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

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

// texture_m is affine in board coordinates: texture point = A * (x, y) + o (metres on the print).
struct TextureAffine {
  Eigen::Matrix2d A;
  Eigen::Vector2d o;
};

TextureAffine texture_affine(const calib::TargetSpec& target) {
  const auto o = target.texture_m({0, 0, 0}), ex = target.texture_m({1, 0, 0}), ey = target.texture_m({0, 1, 0});
  TextureAffine affine;
  affine.A = (Eigen::Matrix2d() << ex.x - o.x, ey.x - o.x, ex.y - o.y, ey.y - o.y).finished();
  affine.o = Eigen::Vector2d(o.x, o.y);
  return affine;
}

// Bounds of projected points, in pixels.
struct ImageExtent {
  double u0, v0, u1, v1;
};

// Where the texture's outer rectangle (print and margin) lands in the image; empty when a corner is
// behind or within 10 cm of the camera, or outside what it projects: then the board is not drawn.
std::optional<ImageExtent> board_image_extent(const Lab& lab, int camera, const geometry::Transform& T_map_camera,
                                              const geometry::Transform& T_camera_board, const TextureAffine& affine,
                                              const cv::Size2d& size, double margin_m) {
  // The inverse of the affine texture_m takes the rectangle's corners to board coordinates.
  const Eigen::Matrix2d Ainv = affine.A.inverse();
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d tex((k & 1) ? size.width + margin_m : -margin_m,
                              (k & 2) ? size.height + margin_m : -margin_m);
    const Eigen::Vector2d b = Ainv * (tex - affine.o);
    const Eigen::Vector3d p_camera = T_camera_board * Eigen::Vector3d(b.x(), b.y(), 0.0);
    if (p_camera.z() < 0.1) return std::nullopt;
    const auto uv = lab.project(camera, T_map_camera * p_camera);
    if (!uv) return std::nullopt;
    u0 = std::min(u0, uv->x()), u1 = std::max(u1, uv->x()), v0 = std::min(v0, uv->y()), v1 = std::max(v1, uv->y());
  }
  return ImageExtent{u0, v0, u1, v1};
}

// The coarsest texture level that still has a texel per ray (image_px_per_m * supersampling per metre).
int texture_level(size_t num_levels, double px_per_m, double image_px_per_m, int supersampling) {
  int level = 0;
  while (level + 1 < static_cast<int>(num_levels) && px_per_m / (1 << (level + 1)) >= image_px_per_m * supersampling)
    ++level;
  return level;
}

// Pixel rows and columns drawn, inclusive.
struct PixelBox {
  int u0, v0, u1, v1;
};

// What drawing the board into one camera's frame needs, fixed for the frame.
struct BoardRaster {
  int width = 0, height = 0;         // image size, px
  const cv::Mat* rays = nullptr;     // CV_32FC2 undistorted (x, y) per pixel centre
  const cv::Mat* depth = nullptr;    // static scene z-depth (CV_32F, m): the board hides behind it
  const cv::Mat* texture = nullptr;  // the texture level sampled
  double texture_scale = 1.0;        // that level's texels per full-resolution texel
  Eigen::Vector3d n;                 // board plane in the camera frame: n . p = d
  double d = 0.0;
  bool front = true;  // the camera sees the printed side
  Eigen::Matrix3d R_board_camera;
  Eigen::Vector3d t_board_camera;
  TextureAffine affine;
  int margin_px = 0;
  double px_per_m = 0.0;
  int supersampling = 1;          // S x S rays per pixel
  double ink = 0.0, paper = 0.0;  // grey levels
  double noise_sigma = 0.0;
  uint64_t seed = 0;
  int camera = 0;
  uint64_t t_us = 0;  // frame time, microseconds (the noise's index)
};

// The board's grey summed over pixel (u, v)'s rays that hit it in front of the static scene;
// `hits` counts those rays.
double board_samples(const BoardRaster& r, int u, int v, int& hits) {
  double acc = 0;
  hits = 0;
  const int S = r.supersampling;
  const cv::Mat& rays = *r.rays;
  const float zs = r.depth->at<float>(v, u);
  for (int j = 0; j < S; ++j)
    for (int i = 0; i < S; ++i) {
      const double su = u + (i + 0.5) / S - 0.5, sv = v + (j + 0.5) / S - 0.5;
      // Bilinear ray between pixel centres.
      const double cu = std::clamp(su, 0.0, r.width - 1.001), cv_ = std::clamp(sv, 0.0, r.height - 1.001);
      const int iu = static_cast<int>(cu), iv = static_cast<int>(cv_);
      const double fu = cu - iu, fv = cv_ - iv;
      const cv::Vec2f r00 = rays.at<cv::Vec2f>(iv, iu), r01 = rays.at<cv::Vec2f>(iv, iu + 1);
      const cv::Vec2f r10 = rays.at<cv::Vec2f>(iv + 1, iu), r11 = rays.at<cv::Vec2f>(iv + 1, iu + 1);
      const double x = (1 - fv) * ((1 - fu) * r00[0] + fu * r01[0]) + fv * ((1 - fu) * r10[0] + fu * r11[0]);
      const double y = (1 - fv) * ((1 - fu) * r00[1] + fu * r01[1]) + fv * ((1 - fu) * r10[1] + fu * r11[1]);
      const Eigen::Vector3d ray(x, y, 1.0);
      const double denom = r.n.dot(ray);
      if (std::abs(denom) < 1e-12) continue;
      const double s = r.d / denom;  // z-depth of the hit
      if (s <= 0 || s >= zs) continue;
      const Eigen::Vector3d b = r.R_board_camera * (s * ray) + r.t_board_camera;
      const Eigen::Vector2d texm = r.affine.A * Eigen::Vector2d(b.x(), b.y()) + r.affine.o;
      const double tx = ((r.margin_px + texm.x() * r.px_per_m - 0.5) + 0.5) * r.texture_scale - 0.5;
      const double ty = ((r.margin_px + texm.y() * r.px_per_m - 0.5) + 0.5) * r.texture_scale - 0.5;
      const float value = sample(*r.texture, tx, ty);
      if (value < 0) continue;
      acc += r.front ? r.ink + (r.paper - r.ink) * value : 0.6 * r.paper;
      ++hits;
    }
  return acc;
}

// Blends the board over the pixels of `box` it covers, by the share of rays that hit it, plus noise.
void raster_board(const BoardRaster& r, const PixelBox& box, cv::Mat& bgr) {
  const int S = r.supersampling;
  const double noise = r.noise_sigma;
  for (int v = box.v0; v <= box.v1; ++v) {
    cv::Vec3b* row = bgr.ptr<cv::Vec3b>(v);
    for (int u = box.u0; u <= box.u1; ++u) {
      int hits = 0;
      const double acc = board_samples(r, u, v, hits);
      if (!hits) continue;
      const int total = S * S;
      cv::Vec3b& p = row[u];
      const double n_add = noise > 0
                               ? noise * detail::gaussian(r.seed, 0x77u ^ static_cast<uint64_t>(r.camera), r.t_us,
                                                          static_cast<uint64_t>(v) * 4096u + static_cast<uint64_t>(u))
                               : 0.0;
      for (int ch = 0; ch < 3; ++ch)
        p[ch] = cv::saturate_cast<uchar>((acc + (total - hits) * p[ch]) / total + n_add * hits / total);
    }
  }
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
  const TextureAffine affine = texture_affine(target_);
  const auto extent = board_image_extent(lab_, camera, T_map_camera, T_camera_board, affine, size, margin_px_ / ppm);
  if (!extent) return;
  const auto [u0, v0, u1, v1] = *extent;
  const PixelBox box{std::max(0, static_cast<int>(std::floor(u0)) - 3),
                     std::max(0, static_cast<int>(std::floor(v0)) - 3),
                     std::min(cal.width - 1, static_cast<int>(std::ceil(u1)) + 3),
                     std::min(cal.height - 1, static_cast<int>(std::ceil(v1)) + 3)};
  if (box.u0 > box.u1 || box.v0 > box.v1) return;
  BoardRaster r;
  r.width = cal.width, r.height = cal.height;
  // Plane in the camera frame: n . p = d.
  r.n = T_camera_board.linear().col(2);
  r.d = r.n.dot(T_camera_board.translation());
  const bool printed_side_z_in = target_.kind != calib::TargetKind::aprilgrid;
  // The camera (origin) on the printed side: for z into the board the origin is at -z (d > 0).
  r.front = printed_side_z_in ? r.d > 0 : r.d < 0;
  // Texture level: about one texel per sample.
  const double image_px_per_m = std::hypot(u1 - u0, v1 - v0) / std::hypot(size.width, size.height);
  const int level = texture_level(texture_levels_.size(), ppm, image_px_per_m, config_.supersampling);
  r.texture = &texture_levels_[level];
  r.texture_scale = 1.0 / (1 << level);
  r.R_board_camera = T_camera_board.linear().transpose();
  r.t_board_camera = -r.R_board_camera * T_camera_board.translation();
  r.affine = affine;
  r.margin_px = margin_px_;
  r.px_per_m = ppm;
  r.depth = &lab_.static_depth(camera);
  r.rays = &rays_[camera];
  r.supersampling = config_.supersampling;
  r.ink = config_.ink, r.paper = config_.paper;
  r.noise_sigma = lab_.config().render.noise_sigma;
  r.seed = lab_.seed();
  r.camera = camera;
  r.t_us = static_cast<uint64_t>(std::llround(t * 1e6));
  raster_board(r, box, bgr);
}

}  // namespace mcl::sim
