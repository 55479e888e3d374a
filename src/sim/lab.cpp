#include "multicam_localization/sim/lab.hpp"

#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "sim_random.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace mcl::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kNoiseMargin = 128;

Eigen::Matrix3d look_at_rotation(const Eigen::Vector3d& position, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (target - position).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();  // looking straight down or up
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Ray/box intersection in the box frame (axis-aligned, centred, half extents h, z from 0 to 2 h.z()).
bool intersect_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                   const Eigen::Vector3d& hi, double& s_hit, int& axis_hit, double& sign_hit) {
  double t0 = 0.0, t1 = kInf;
  int axis = -1;
  double sign = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    double sa = -1.0;
    if (ta > tb) {
      std::swap(ta, tb);
      sa = 1.0;
    }
    if (ta > t0) {
      t0 = ta;
      axis = a;
      sign = sa;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // ray starts inside
  s_hit = t0;
  axis_hit = axis;
  sign_hit = sign;
  return true;
}

struct Hit {
  int id = 0;  // 0: nothing
  double s = kInf;
  Eigen::Vector3d bgr = Eigen::Vector3d::Zero();
};

// Smooth value noise in [-1, 1] on a lattice of `cell` metres (bilinear between hashed lattice
// values): the fine texture of walls and boxes that a stereo matcher needs.
double value_noise(uint64_t seed, double a, double b, double cell) {
  const double x = a / cell, y = b / cell;
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  auto at = [&](int64_t i, int64_t j) {
    return 2.0 * detail::uniform01(detail::hash(seed, 0x77u, static_cast<uint64_t>(i), static_cast<uint64_t>(j))) - 1.0;
  };
  const double tx = x - fx, ty = y - fy;
  return (1 - ty) * ((1 - tx) * at(ix, iy) + tx * at(ix + 1, iy)) +
         ty * ((1 - tx) * at(ix, iy + 1) + tx * at(ix + 1, iy + 1));
}

cv::Vec3b to_bgr8(const Eigen::Vector3d& c) {
  return {cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]), cv::saturate_cast<uint8_t>(c[2])};
}

}  // namespace

// ------------------------------------------------------------------------------------------ scene
struct Lab::Scene {
  cv::Mat texture;  // CV_8UC3, row 0 at the floor's max y (reads normally seen from above)
  double texel = 0.002;
  Eigen::Vector2d fmin, fmax;
  double wall_h = 3.0;
  struct Box {
    Eigen::Isometry3d T_box_map;
    Eigen::Vector3d lo, hi, bgr;
  };
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;  // the appearance's static distractors
  Eigen::Vector3d light;
  double ambient = 0.45, diffuse = 0.65;
  uint64_t seed = 0;
  cv::Mat noise_pos, noise_neg;  // CV_8UC3 noise field, added / subtracted with a per-frame offset

  // Adds the noise field's crop at the offset drawn from hash h; `mirrored` takes it point-mirrored.
  void add_noise(uint64_t h, bool mirrored, cv::Mat& img) const {
    const cv::Rect roi(static_cast<int>(h % kNoiseMargin), static_cast<int>((h >> 20) % kNoiseMargin), img.cols,
                       img.rows);
    if (!mirrored) {
      cv::add(img, noise_pos(roi), img);
      cv::subtract(img, noise_neg(roi), img);
      return;
    }
    cv::Mat flipped;
    cv::flip(noise_pos(roi), flipped, -1);
    cv::add(img, flipped, img);
    cv::flip(noise_neg(roi), flipped, -1);
    cv::subtract(img, flipped, img);
  }

  Eigen::Vector3d floor_colour(double x, double y) const {
    const double tx = std::clamp((x - fmin.x()) / texel - 0.5, 0.0, texture.cols - 1.001);
    const double ty = std::clamp((fmax.y() - y) / texel - 0.5, 0.0, texture.rows - 1.001);
    const int ix = static_cast<int>(tx), iy = static_cast<int>(ty);
    const double fx = tx - ix, fy = ty - iy;
    const cv::Vec3b* r0 = texture.ptr<cv::Vec3b>(iy);
    const cv::Vec3b* r1 = texture.ptr<cv::Vec3b>(iy + 1);
    Eigen::Vector3d c;
    for (int k = 0; k < 3; ++k) {
      c[k] = (1 - fy) * ((1 - fx) * r0[ix][k] + fx * r0[ix + 1][k]) + fy * ((1 - fx) * r1[ix][k] + fx * r1[ix + 1][k]);
    }
    return c;
  }

  // Colour and ray parameter (p = o + s d) of the first static surface along the ray.
  void shade(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d& bgr, double& s) const {
    s = kInf;
    shade_objects(o, d, bgr, s);
    shade_room(o, d, bgr, s);
  }

  // The boxes and cylinders standing in the room: where one is hit nearer than s, its colour and s.
  void shade_objects(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d& bgr, double& s) const {
    for (const auto& b : boxes) {
      const Eigen::Vector3d ob = b.T_box_map * o;
      const Eigen::Vector3d db = b.T_box_map.linear() * d;
      double sh;
      int axis;
      double sign;
      if (intersect_box(ob, db, b.lo, b.hi, sh, axis, sign) && sh < s) {
        s = sh;
        Eigen::Vector3d n_box = Eigen::Vector3d::Zero();
        n_box[axis] = sign;
        const Eigen::Vector3d n = b.T_box_map.linear().transpose() * n_box;
        const Eigen::Vector3d p = ob + sh * db;  // texture coordinates on the face: the two other axes
        const double grain = value_noise(seed, p[(axis + 1) % 3], p[(axis + 2) % 3], 0.008);
        bgr = b.bgr * (ambient + diffuse * std::max(0.0, n.dot(light))) * (1.0 + 0.12 * grain);
      }
    }
    for (const auto& c : cylinders) {
      double sh, z;
      Eigen::Vector3d n;
      if (intersect_cylinder(c, o, d, sh, z, n) && sh < s) {
        s = sh;
        bgr = c.colour_at(z) * (ambient + diffuse * std::max(0.0, n.dot(light)));
      }
    }
  }

  // The floor, walls and ceiling: where the ray leaves the room, if nearer than s, its colour and s.
  void shade_room(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d& bgr, double& s) const {
    if (d.z() < 0.0) {
      const double sf = -o.z() / d.z();
      const double x = o.x() + sf * d.x(), y = o.y() + sf * d.y();
      if (x >= fmin.x() && x <= fmax.x() && y >= fmin.y() && y <= fmax.y()) {
        if (sf < s) {
          s = sf;
          bgr = floor_colour(x, y);
        }
        return;
      }
    }
    // Walls (the floor rectangle's edges) and the ceiling.
    double sw = kInf;
    int wall = 0;
    for (int a = 0; a < 2; ++a) {
      if (std::abs(d[a]) < 1e-15) continue;
      const double bound = d[a] > 0 ? fmax[a] : fmin[a];
      const double sa = (bound - o[a]) / d[a];
      if (sa < sw) {
        sw = sa;
        wall = 2 * a + (d[a] > 0 ? 1 : 0);
      }
    }
    const double z = o.z() + sw * d.z();
    if (z > wall_h && d.z() > 0.0) {
      const double sc = (wall_h - o.z()) / d.z();
      if (sc < s) {
        s = sc;
        bgr = Eigen::Vector3d(225, 228, 230);
      }
      return;
    }
    if (sw < s) {
      s = sw;
      static const Eigen::Vector3d wall_bgr[4] = {{190, 205, 212}, {180, 196, 205}, {196, 208, 214}, {186, 200, 210}};
      if (z < 0.10) {
        bgr = Eigen::Vector3d(75, 78, 80);  // skirting
      } else {
        bgr = wall_bgr[wall];
        const double along = (wall < 2) ? o.y() + sw * d.y() : o.x() + sw * d.x();
        if (std::abs(z - 1.0) < 0.02) bgr *= 0.85;                       // a rail at 1 m
        if (std::fmod(std::abs(along) + 10.0, 1.5) < 0.02) bgr *= 0.92;  // panel seams
        bgr *= 1.0 + 0.05 * value_noise(seed, along, z, 0.01);           // paint texture
      }
    }
  }
};

// ------------------------------------------------------------------------------------------ camera
struct Lab::CameraData {
  LabCamera cfg;
  camera::CameraCalibration calib;
  camera::PinholeCamera pinhole;
  geometry::Transform T_map_camera;
  cv::Mat rays;   // CV_32FC2 (H+2) x (W+2): undistorted normalized (x, y) of pixel (u, v) at (v+1, u+1)
  cv::Mat image;  // static scene, CV_8UC3
  cv::Mat depth;  // static z-depth at pixel centres, CV_32F

  Eigen::Vector2d ray_at(double u, double v) const {
    const double x = std::clamp(u + 1.0, 0.0, rays.cols - 1.001), y = std::clamp(v + 1.0, 0.0, rays.rows - 1.001);
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const double fx = x - ix, fy = y - iy;
    const cv::Vec2f* r0 = rays.ptr<cv::Vec2f>(iy);
    const cv::Vec2f* r1 = rays.ptr<cv::Vec2f>(iy + 1);
    Eigen::Vector2d out;
    for (int k = 0; k < 2; ++k) {
      out[k] =
          (1 - fy) * ((1 - fx) * r0[ix][k] + fx * r0[ix + 1][k]) + fy * ((1 - fx) * r1[ix][k] + fx * r1[ix + 1][k]);
    }
    return out;
  }
};

namespace {

// Undistorted normalized coordinates of every pixel (and a one-pixel ring around the image), by
// Newton's method warm-started from the neighbouring pixel.
cv::Mat compute_ray_map(const camera::PinholeCamera& cam) {
  const int W = cam.width(), H = cam.height();
  cv::Mat rays(H + 2, W + 2, CV_32FC2);
  cv::parallel_for_(cv::Range(0, H + 2), [&](const cv::Range& range) {
    for (int row = range.start; row < range.end; ++row) {
      const double v = row - 1.0;
      Eigen::Vector2d x((-1.0 - cam.cx()) / cam.fx(), (v - cam.cy()) / cam.fy());
      cv::Vec2f* out = rays.ptr<cv::Vec2f>(row);
      for (int col = 0; col < W + 2; ++col) {
        const double u = col - 1.0;
        const Eigen::Vector2d xd((u - cam.cx()) / cam.fx(), (v - cam.cy()) / cam.fy());
        bool ok = false;
        for (int it = 0; it < 30; ++it) {
          const Eigen::Vector2d r = cam.distort(x) - xd;
          if (r.squaredNorm() < 1e-26) {
            ok = true;
            break;
          }
          x -= cam.distort_jacobian(x).inverse() * r;
          if (!x.allFinite()) break;
        }
        if (!ok) {
          const auto y = cam.undistort_normalized(xd);
          x = y ? *y : xd;
          ok = static_cast<bool>(y);
        }
        out[col] = ok ? cv::Vec2f(static_cast<float>(x.x()), static_cast<float>(x.y()))
                      : cv::Vec2f(std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN());
        if (!ok) x = xd;
      }
    }
  });
  return rays;
}

}  // namespace

namespace {

// Supersampled coverage fill: each texel in the box gets the colour_at colours of its 4x4 samples
// blended in by the fraction of samples that hit (anti-aliased, exact edges).
template <typename F>
void paint_region(cv::Mat& tex, double texel, const Eigen::Vector2d& fmin, double fmax_y, const Eigen::Vector2d& lo,
                  const Eigen::Vector2d& hi, F colour_at) {
  const int c0 = std::max(0, static_cast<int>(std::floor((lo.x() - fmin.x()) / texel)) - 1);
  const int c1 = std::min(tex.cols - 1, static_cast<int>(std::ceil((hi.x() - fmin.x()) / texel)) + 1);
  const int r0 = std::max(0, static_cast<int>(std::floor((fmax_y - hi.y()) / texel)) - 1);
  const int r1 = std::min(tex.rows - 1, static_cast<int>(std::ceil((fmax_y - lo.y()) / texel)) + 1);
  constexpr int S = 4;
  for (int r = r0; r <= r1; ++r) {
    cv::Vec3b* row = tex.ptr<cv::Vec3b>(r);
    for (int c = c0; c <= c1; ++c) {
      Eigen::Vector3d acc = Eigen::Vector3d::Zero();
      int hits = 0;
      for (int j = 0; j < S; ++j) {
        for (int i = 0; i < S; ++i) {
          const double x = fmin.x() + (c + (i + 0.5) / S) * texel;
          const double y = fmax_y - (r + (j + 0.5) / S) * texel;
          Eigen::Vector3d col;
          if (colour_at(x, y, col)) {
            acc += col;
            ++hits;
          }
        }
      }
      if (hits == 0) continue;
      const double a = static_cast<double>(hits) / (S * S);
      for (int k = 0; k < 3; ++k) row[c][k] = cv::saturate_cast<uint8_t>(a * acc[k] / hits + (1.0 - a) * row[c][k]);
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------ encode
std::vector<uint8_t> encode_jpeg_bgr(const cv::Mat& bgr, int quality) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("encode_jpeg_bgr: expected a non-empty BGR8 image");
  // One encoder per thread: a TurboJPEG handle is not thread-safe, and creating one per frame costs
  // more than encoding a small frame.
  thread_local ingest::JpegEncoder encoder;
  return encoder.encode(bgr, quality);
}

namespace {

// The floor texture being painted: texel size, and the floor's corners (row 0 at fmax.y()).
struct FloorCanvas {
  cv::Mat& texture;
  double texel;
  Eigen::Vector2d fmin, fmax;
};

// Grey vinyl floor: low-frequency mottling, fine grain, tile joints every 0.6 m.
void paint_floor(FloorCanvas& f, int tw, int th, cv::RNG& rng) {
  cv::Mat low(std::max(2, th / 60), std::max(2, tw / 60), CV_8U);
  rng.fill(low, cv::RNG::NORMAL, 128.0, 5.0);
  cv::Mat mottle, mottle3;
  cv::resize(low, mottle, cv::Size(tw, th), 0, 0, cv::INTER_CUBIC);
  cv::cvtColor(mottle, mottle3, cv::COLOR_GRAY2BGR);
  cv::add(mottle3, cv::Scalar(150 - 128, 156 - 128, 158 - 128), f.texture);
  // Fine grain (grey, so colour thresholds are unaffected): what a real floor offers a stereo matcher.
  cv::Mat grain(th, tw, CV_8U), grain3;
  rng.fill(grain, cv::RNG::NORMAL, 128.0, 7.0);
  cv::cvtColor(grain, grain3, cv::COLOR_GRAY2BGR);
  cv::subtract(f.texture, cv::Scalar::all(128), f.texture);  // (the floor is > 128 everywhere here: no clipping)
  cv::add(f.texture, grain3, f.texture);
  const double tile = 0.6;
  const int joint_px = std::max(1, static_cast<int>(std::lround(0.004 / f.texel)));
  for (double x = std::ceil(f.fmin.x() / tile) * tile; x < f.fmax.x(); x += tile) {
    const int c = static_cast<int>(std::lround((x - f.fmin.x()) / f.texel));
    cv::line(f.texture, {c, 0}, {c, th - 1}, cv::Scalar(118, 122, 124), joint_px);
  }
  for (double y = std::ceil(f.fmin.y() / tile) * tile; y < f.fmax.y(); y += tile) {
    const int r = static_cast<int>(std::lround((f.fmax.y() - y) / f.texel));
    cv::line(f.texture, {0, r}, {tw - 1, r}, cv::Scalar(118, 122, 124), joint_px);
  }
}

// A checkerboard: white paper with black squares.
void paint_board(FloorCanvas& f, const FloorCheckerboard& b) {
  const double s = b.square_size_m, m = b.margin_m;
  const Eigen::Vector2d ex(std::cos(b.yaw_rad), std::sin(b.yaw_rad)), ey(-std::sin(b.yaw_rad), std::cos(b.yaw_rad));
  const double bx0 = -s - m, bx1 = b.cols * s + m, by0 = -s - m, by1 = b.rows * s + m;
  Eigen::Vector2d lo(kInf, kInf), hi(-kInf, -kInf);
  for (double bx : {bx0, bx1}) {
    for (double by : {by0, by1}) {
      const Eigen::Vector2d p = b.origin_m + bx * ex + by * ey;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  paint_region(f.texture, f.texel, f.fmin, f.fmax.y(), lo, hi, [&](double x, double y, Eigen::Vector3d& col) {
    const Eigen::Vector2d d = Eigen::Vector2d(x, y) - b.origin_m;
    const double bx = d.dot(ex), by = d.dot(ey);
    if (bx < bx0 || bx > bx1 || by < by0 || by > by1) return false;
    const bool in_squares = bx >= -s && bx < b.cols * s && by >= -s && by < b.rows * s;
    const bool black =
        in_squares && ((static_cast<long>(std::floor(bx / s)) + static_cast<long>(std::floor(by / s))) % 2 == 0);
    col = black ? Eigen::Vector3d(28, 28, 28) : Eigen::Vector3d(236, 238, 238);
    return true;
  });
}

// AprilTags (tag36h11 bitmaps from libapriltag) on white paper with one extra cell of margin; returns
// each tag's truth.
std::vector<TagTruth> paint_tags(FloorCanvas& f, const std::vector<FloorTag>& tags) {
  std::vector<TagTruth> truths;
  if (tags.empty()) return truths;
  apriltag_family_t* family = tag36h11_create();
  for (const auto& t : tags) {
    image_u8_t* bitmap = apriltag_to_image(family, static_cast<int>(t.id));
    const int n = bitmap->width;  // 10 cells for tag36h11 (black square: 8 cells)
    const double cell = t.size_m / family->width_at_border;
    const double half_paper = (n / 2.0 + 1.0) * cell;
    const Eigen::Vector2d ex(std::cos(t.yaw_rad), std::sin(t.yaw_rad)), ey(-std::sin(t.yaw_rad), std::cos(t.yaw_rad));
    const Eigen::Vector2d lo = t.centre_m - Eigen::Vector2d::Constant(half_paper * 1.5);
    const Eigen::Vector2d hi = t.centre_m + Eigen::Vector2d::Constant(half_paper * 1.5);
    paint_region(f.texture, f.texel, f.fmin, f.fmax.y(), lo, hi, [&](double x, double y, Eigen::Vector3d& col) {
      const Eigen::Vector2d d = Eigen::Vector2d(x, y) - t.centre_m;
      const double tx = d.dot(ex), ty = d.dot(ey);
      if (std::abs(tx) > half_paper || std::abs(ty) > half_paper) return false;
      const int ci = static_cast<int>(std::floor(tx / cell + n / 2.0));
      const int ri = static_cast<int>(std::floor(n / 2.0 - ty / cell));  // bitmap row 0 at +y_tag
      uint8_t v = 255;
      if (ci >= 0 && ci < n && ri >= 0 && ri < n) v = bitmap->buf[ri * bitmap->stride + ci];
      col = v > 127 ? Eigen::Vector3d(236, 238, 238) : Eigen::Vector3d(28, 28, 28);
      return true;
    });
    TagTruth truth;
    truth.id = t.id;
    truth.size_m = t.size_m;
    truth.centre_m = Eigen::Vector3d(t.centre_m.x(), t.centre_m.y(), 0.0);
    const double h = t.size_m / 2.0;
    const Eigen::Vector2d corner_tag[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d p = t.centre_m + corner_tag[k].x() * ex + corner_tag[k].y() * ey;
      truth.corners_m[k] = Eigen::Vector3d(p.x(), p.y(), 0.0);
    }
    truth.T_map_tag = Eigen::Isometry3d::Identity();
    truth.T_map_tag.linear() = Eigen::AngleAxisd(t.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    truth.T_map_tag.translation() = truth.centre_m;
    truths.push_back(truth);
    // image_u8_destroy lives in libapriltag-utils, which the core does not link; it frees exactly these.
    free(bitmap->buf);
    free(bitmap);
  }
  tag36h11_destroy(family);
  return truths;
}

// Reference points: orange discs with their number printed beside them, away from the room centre.
void paint_reference_points(FloorCanvas& f, const LabParams& config) {
  const double r = config.reference_point_radius_m;
  const Eigen::Vector3d& orange = config.reference_point_bgr;
  const Eigen::Vector2d centre = config.floor_centre();
  for (const auto& p : config.reference_points) {
    const Eigen::Vector2d c = p.position_m.head<2>();
    paint_region(f.texture, f.texel, f.fmin, f.fmax.y(), c - Eigen::Vector2d::Constant(r),
                 c + Eigen::Vector2d::Constant(r), [&](double x, double y, Eigen::Vector3d& col) {
                   if ((Eigen::Vector2d(x, y) - c).squaredNorm() > r * r) return false;
                   col = orange;
                   return true;
                 });
    if (config.draw_reference_numbers) {
      Eigen::Vector2d out = c - centre;
      out = out.norm() > 1e-6 ? out.normalized() : Eigen::Vector2d(1, 0);
      const Eigen::Vector2d at = c + out * (r + 0.06);
      const std::string text = std::to_string(p.id);
      const double scale = 0.05 / f.texel / 22.0;  // ~5 cm tall digits
      const int thickness = std::max(1, static_cast<int>(std::lround(0.006 / f.texel)));
      int baseline = 0;
      const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
      const cv::Point org(static_cast<int>(std::lround((at.x() - f.fmin.x()) / f.texel)) - ts.width / 2,
                          static_cast<int>(std::lround((f.fmax.y() - at.y()) / f.texel)) + ts.height / 2);
      cv::putText(f.texture, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(35, 35, 35), thickness,
                  cv::LINE_AA);
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------ lab
Lab::~Lab() = default;

Lab::Lab(LabParams config, uint64_t seed) : config_(std::move(config)), seed_(seed), robot_(config_.robot, seed) {
  std::string problem = config_.validate();
  if (problem.empty()) {
    config_.resolve_timing(seed_);
    problem = config_.validate();
  }
  if (!problem.empty()) throw std::invalid_argument("sim lab config: " + problem);
  const auto& rc = config_.render;

  scene_ = std::make_unique<Scene>();
  Scene& sc = *scene_;
  sc.texel = rc.floor_texel_m;
  sc.fmin = config_.floor_min_m;
  sc.fmax = config_.floor_min_m + config_.floor_size_m;
  sc.wall_h = config_.wall_height_m;
  sc.light = rc.light_dir_map.normalized();
  sc.ambient = rc.ambient;
  sc.diffuse = rc.diffuse;
  sc.seed = seed;
  sc.cylinders = config_.appearance.distractors;
  const int tw = static_cast<int>(std::ceil(config_.floor_size_m.x() / sc.texel));
  const int th = static_cast<int>(std::ceil(config_.floor_size_m.y() / sc.texel));
  // One generator, drawn in this order (floor, then the noise field): a seed gives one lab.
  cv::RNG rng(seed ^ 0x5eedf100ull);
  FloorCanvas floor{sc.texture, sc.texel, sc.fmin, sc.fmax};
  paint_floor(floor, tw, th, rng);
  if (config_.board.enabled) paint_board(floor, config_.board);
  tags_ = paint_tags(floor, config_.tags);
  paint_reference_points(floor, config_);
  for (const auto& b : config_.obstacles) {
    Scene::Box box;
    Eigen::Isometry3d T_map_box = Eigen::Isometry3d::Identity();
    T_map_box.linear() = Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_map_box.translation() = Eigen::Vector3d(b.centre_m.x(), b.centre_m.y(), 0.0);
    box.T_box_map = T_map_box.inverse();
    box.lo = Eigen::Vector3d(-b.size_m.x() / 2, -b.size_m.y() / 2, 0.0);
    box.hi = Eigen::Vector3d(b.size_m.x() / 2, b.size_m.y() / 2, b.size_m.z());
    box.bgr = b.bgr;
    sc.boxes.push_back(box);
  }

  // ---- sensor noise field
  int max_w = config_.stereo.enabled ? config_.stereo.width : 16,
      max_h = config_.stereo.enabled ? config_.stereo.height : 16;
  for (const auto& c : config_.cameras) {
    max_w = std::max(max_w, c.width);
    max_h = std::max(max_h, c.height);
  }
  if (rc.noise_sigma > 0.0) {
    cv::Mat noise(max_h + kNoiseMargin, max_w + kNoiseMargin, CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, rc.noise_sigma);
    cv::Mat neg = -noise;
    noise.convertTo(sc.noise_pos, CV_8UC3);  // saturates negatives to 0
    neg.convertTo(sc.noise_neg, CV_8UC3);
  }

  for (const auto& cc : config_.cameras) cameras_.push_back(render_static_camera(cc));
}

std::unique_ptr<Lab::CameraData> Lab::render_static_camera(const LabCamera& cc) const {
  // Rays, the static image (supersampled, vignetted) and the static depth of one camera.
  const Scene& sc = *scene_;
  const auto& rc = config_.render;
  auto data = std::make_unique<CameraData>();
  CameraData& c = *data;
  c.cfg = cc;
  c.calib.camera_name = cc.name;
  c.calib.width = cc.width;
  c.calib.height = cc.height;
  c.calib.K << cc.fx, 0.0, cc.cx, 0.0, cc.fy, cc.cy, 0.0, 0.0, 1.0;
  c.calib.distortion_model = "plumb_bob";
  c.calib.D = cc.D.empty() ? std::vector<double>(5, 0.0) : cc.D;
  c.calib.set_monocular_projection();
  c.pinhole = c.calib.pinhole();
  c.T_map_camera = geometry::make_transform(look_at_rotation(cc.position_m, cc.look_at_m, cc.roll_rad), cc.position_m);
  c.rays = compute_ray_map(c.pinhole);
  c.image.create(cc.height, cc.width, CV_8UC3);
  c.depth.create(cc.height, cc.width, CV_32F);
  const int S = rc.supersampling;
  const Eigen::Matrix3d R = c.T_map_camera.linear();
  const Eigen::Vector3d o = c.T_map_camera.translation();
  const double r_corner2 =
      std::pow(std::max(cc.cx, cc.width - cc.cx), 2) + std::pow(std::max(cc.cy, cc.height - cc.cy), 2);
  cv::parallel_for_(cv::Range(0, cc.height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      cv::Vec3b* img = c.image.ptr<cv::Vec3b>(v);
      float* dep = c.depth.ptr<float>(v);
      for (int u = 0; u < cc.width; ++u) {
        Eigen::Vector3d acc = Eigen::Vector3d::Zero();
        int n = 0;
        for (int j = 0; j < S; ++j) {
          for (int i = 0; i < S; ++i) {
            const Eigen::Vector2d xy = c.ray_at(u + (i + 0.5) / S - 0.5, v + (j + 0.5) / S - 0.5);
            if (!xy.allFinite()) continue;
            Eigen::Vector3d col;
            double s;
            sc.shade(o, R * Eigen::Vector3d(xy.x(), xy.y(), 1.0), col, s);
            if (std::isfinite(s)) {
              acc += col;
              ++n;
            }
          }
        }
        const cv::Vec2f centre = c.rays.at<cv::Vec2f>(v + 1, u + 1);
        double s = kInf;
        if (std::isfinite(centre[0])) {
          Eigen::Vector3d col;
          sc.shade(o, R * Eigen::Vector3d(centre[0], centre[1], 1.0), col, s);
        }
        dep[u] = static_cast<float>(s);  // ray (x, y, 1): the parameter is the z-depth
        const double r2 = (u - cc.cx) * (u - cc.cx) + (v - cc.cy) * (v - cc.cy);
        const double gain = 1.0 - rc.vignetting * r2 / r_corner2;
        img[u] = n > 0 ? to_bgr8(acc / n * gain) : cv::Vec3b(0, 0, 0);
      }
    }
  });
  return data;
}

const Lab::CameraData& Lab::cam(int camera) const {
  if (camera < 0 || camera >= num_cameras()) {
    throw std::out_of_range("sim lab: camera index " + std::to_string(camera) + " out of range (0.." +
                            std::to_string(num_cameras() - 1) + ")");
  }
  return *cameras_[static_cast<size_t>(camera)];
}

const std::string& Lab::camera_name(int camera) const { return cam(camera).cfg.name; }
const camera::CameraCalibration& Lab::calibration(int camera) const { return cam(camera).calib; }
const geometry::Transform& Lab::T_map_camera(int camera) const { return cam(camera).T_map_camera; }
const cv::Mat& Lab::static_image(int camera) const { return cam(camera).image; }
const cv::Mat& Lab::static_depth(int camera) const { return cam(camera).depth; }

std::optional<Eigen::Vector2d> Lab::project(int camera, const Eigen::Vector3d& p_map) const {
  const auto& c = cam(camera);
  return c.pinhole.project(c.T_map_camera.inverse() * p_map);
}

std::vector<Eigen::Vector3d> Lab::board_corners() const {
  std::vector<Eigen::Vector3d> out;
  const auto& b = config_.board;
  if (!b.enabled) return out;
  const Eigen::Vector2d ex(std::cos(b.yaw_rad), std::sin(b.yaw_rad)), ey(-std::sin(b.yaw_rad), std::cos(b.yaw_rad));
  for (int r = 0; r < b.rows; ++r) {
    for (int c = 0; c < b.cols; ++c) {
      const Eigen::Vector2d p = b.origin_m + c * b.square_size_m * ex + r * b.square_size_m * ey;
      out.emplace_back(p.x(), p.y(), 0.0);
    }
  }
  return out;
}

bool Lab::marker_visible(int camera, double t, double margin_px) const {
  const auto& c = cam(camera);
  if (config_.one_camera_stretch.blinds(c.cfg.name, t)) return false;
  const Eigen::Vector3d p_camera = c.T_map_camera.inverse() * robot_.marker_in_map(t);
  const auto uv = c.pinhole.project(p_camera);
  if (!uv || !c.pinhole.in_image(*uv, margin_px)) return false;
  const int u = std::clamp(static_cast<int>(std::lround(uv->x())), 0, c.cfg.width - 1);
  const int v = std::clamp(static_cast<int>(std::lround(uv->y())), 0, c.cfg.height - 1);
  if (!(c.depth.at<float>(v, u) > p_camera.z())) return false;
  // People walking between the camera and the marker.
  const Eigen::Vector3d o = c.T_map_camera.translation(), d = robot_.marker_in_map(t) - o;
  for (const auto& w : config_.appearance.walkers) {
    Cylinder body = w.body;
    double s, z;
    Eigen::Vector3d n;
    if (w.position(t, body.centre_m) && intersect_cylinder(body, o, d, s, z, n) && s < 1.0) return false;
  }
  return true;
}

// ------------------------------------------------------------------------------------------ robot
namespace {

struct RobotGeometry {
  double hx, hy, hb, rm, zc, rs;
  Eigen::Vector3d base_bgr, top_bgr, mast_bgr, marker_bgr, light_b;
  double ambient, diffuse;
  double specular = 0.0, shininess = 30.0;  // Phong highlight on the marker

  Hit cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    Hit best;
    auto shade = [&](const Eigen::Vector3d& albedo, const Eigen::Vector3d& n) {
      return albedo * (ambient + diffuse * std::max(0.0, n.dot(light_b)));
    };
    {  // marker sphere
      const Eigen::Vector3d oc = o - Eigen::Vector3d(0, 0, zc);
      const double a = d.squaredNorm(), b = 2.0 * d.dot(oc), c = oc.squaredNorm() - rs * rs;
      const double disc = b * b - 4 * a * c;
      if (disc >= 0.0) {
        const double s = (-b - std::sqrt(disc)) / (2 * a);
        if (s > 0.0 && s < best.s) {
          best.id = 3;
          best.s = s;
          const Eigen::Vector3d n = (oc + s * d) / rs;
          best.bgr = shade(marker_bgr, n);
          if (specular > 0.0) {
            const Eigen::Vector3d r = 2.0 * n.dot(light_b) * n - light_b;  // the light's reflection
            best.bgr += Eigen::Vector3d::Constant(255.0 * specular *
                                                  std::pow(std::max(0.0, r.dot(-d.normalized())), shininess));
          }
        }
      }
    }
    {  // mast
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-18) {
        const double b = 2.0 * (o.x() * d.x() + o.y() * d.y()), c = o.x() * o.x() + o.y() * o.y() - rm * rm;
        const double disc = b * b - 4 * a * c;
        if (disc >= 0.0) {
          const double s = (-b - std::sqrt(disc)) / (2 * a);
          const double z = o.z() + s * d.z();
          if (s > 0.0 && s < best.s && z >= hb && z <= zc) {
            best.id = 2;
            best.s = s;
            const Eigen::Vector3d p = o + s * d;
            best.bgr = shade(mast_bgr, Eigen::Vector3d(p.x(), p.y(), 0.0) / rm);
          }
        }
      }
    }
    {  // base
      double s;
      int axis;
      double sign;
      if (intersect_box(o, d, Eigen::Vector3d(-hx, -hy, 0.0), Eigen::Vector3d(hx, hy, hb), s, axis, sign) &&
          s < best.s) {
        best.id = 1;
        best.s = s;
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n[axis] = sign;
        best.bgr = shade(axis == 2 ? top_bgr : base_bgr, n);
      }
    }
    return best;
  }
};

// The robot's shapes and colours in base_link; light_base: the light's direction in base_link.
RobotGeometry robot_geometry(const LabRobot& rcfg, const RenderParams& render, const AppearanceParams& appearance,
                             const Eigen::Vector3d& light_base) {
  RobotGeometry g;
  g.hx = rcfg.base_length_m / 2;
  g.hy = rcfg.base_width_m / 2;
  g.hb = rcfg.base_height_m;
  g.rm = rcfg.mast_radius_m;
  g.zc = rcfg.marker_height_m();
  g.rs = rcfg.marker_radius_m();
  g.base_bgr = rcfg.base_bgr;
  g.top_bgr = rcfg.base_bgr * 1.3;
  g.mast_bgr = rcfg.mast_bgr;
  g.marker_bgr = rcfg.marker_bgr;
  g.light_b = light_base;
  g.ambient = render.ambient;
  g.diffuse = render.diffuse;
  g.specular = appearance.specular;
  g.shininess = appearance.shininess;
  return g;
}

// Pixel box (u0, v0, u1, v1, inclusive) of the image of the robot's bounding box, plus a margin for
// lens curvature; the whole image when a corner is behind or beside the camera; nullopt when the
// robot is out of the image.
std::optional<std::array<int, 4>> robot_image_box(const camera::PinholeCamera& pinhole, int W, int H,
                                                  const Eigen::Isometry3d& T_camera_map,
                                                  const Eigen::Isometry3d& T_map_base, const RobotGeometry& g) {
  const double rxy = std::max({std::hypot(g.hx, g.hy), g.rs, g.rm});
  double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p_base((k & 1) ? rxy : -rxy, (k & 2) ? rxy : -rxy, (k & 4) ? g.zc + g.rs : 0.0);
    const Eigen::Vector3d p_camera = T_camera_map * (T_map_base * p_base);
    if (p_camera.z() < 0.05) return std::array<int, 4>{0, 0, W - 1, H - 1};
    const auto uv = pinhole.project(p_camera);
    if (!uv) return std::array<int, 4>{0, 0, W - 1, H - 1};
    u0 = std::min(u0, uv->x());
    u1 = std::max(u1, uv->x());
    v0 = std::min(v0, uv->y());
    v1 = std::max(v1, uv->y());
  }
  const double margin = 4.0 + 0.02 * std::max(u1 - u0, v1 - v0);
  if (u1 < -margin || v1 < -margin || u0 > W - 1 + margin || v0 > H - 1 + margin) return std::nullopt;
  return std::array<int, 4>{std::max(0, static_cast<int>(std::floor(u0 - margin))),
                            std::max(0, static_cast<int>(std::floor(v0 - margin))),
                            std::min(W - 1, static_cast<int>(std::ceil(u1 + margin))),
                            std::min(H - 1, static_cast<int>(std::ceil(v1 + margin)))};
}

// One pixel (u, v) over the robot: h are its four corners' hits, zs the static scene's depth. A
// pixel whose corners agree is filled from its centre ray; an edge is supersampled (S x S) over the
// background. cast_at(u, v) casts the ray through (u, v).
template <typename Cast>
void composite_robot_pixel(const Hit* const h[4], double zs, int u, int v, int S, const Cast& cast_at, cv::Vec3b& px) {
  bool any = false, same = true;
  for (int k = 0; k < 4; ++k) {
    const bool vis = h[k]->id != 0 && h[k]->s < zs;
    any = any || vis;
    same = same && vis && h[k]->id == h[0]->id;
  }
  if (!any && h[0]->id == 0 && h[1]->id == 0 && h[2]->id == 0 && h[3]->id == 0) return;
  if (same) {
    const Hit centre = cast_at(u, v);
    if (centre.id != 0 && centre.s < zs) {
      px = to_bgr8(centre.bgr);
      return;
    }
  }
  const cv::Vec3b background = px;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (int b = 0; b < S; ++b) {
    for (int a = 0; a < S; ++a) {
      const Hit x = cast_at(u + (a + 0.5) / S - 0.5, v + (b + 0.5) / S - 0.5);
      if (x.id != 0 && x.s < zs) {
        acc += x.bgr;
      } else {
        acc += Eigen::Vector3d(background[0], background[1], background[2]);
      }
    }
  }
  px = to_bgr8(acc / (S * S));
}

}  // namespace

void Lab::draw_robot(const CameraData& c, const RobotState& state, cv::Mat& out, const cv::Mat& depth, int row_lo,
                     int row_hi) const {
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  T_map_base.linear() = Eigen::AngleAxisd(state.pose.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_map_base.translation() = Eigen::Vector3d(state.pose.x_m, state.pose.y_m, 0.0);
  const Eigen::Isometry3d T_base_camera = T_map_base.inverse() * c.T_map_camera;
  const RobotGeometry g = robot_geometry(config_.robot, config_.render, config_.appearance,
                                         T_map_base.linear().transpose() * scene_->light);
  const auto box = robot_image_box(c.pinhole, c.cfg.width, c.cfg.height, c.T_map_camera.inverse(), T_map_base, g);
  if (!box) return;
  const int bu0 = (*box)[0], bu1 = (*box)[2];
  const int bv0 = std::max((*box)[1], row_lo), bv1 = std::min((*box)[3], row_hi);
  if (bu0 > bu1 || bv0 > bv1) return;

  const Eigen::Vector3d o = T_base_camera.translation();
  const Eigen::Matrix3d R = T_base_camera.linear();
  auto cast_at = [&](double u, double v) {
    const Eigen::Vector2d xy = c.ray_at(u, v);
    if (!xy.allFinite()) return Hit{};
    return g.cast(o, R * Eigen::Vector3d(xy.x(), xy.y(), 1.0));
  };
  // Hits at pixel corners, shared by the four pixels around each.
  const int bw = bu1 - bu0 + 1, bh = bv1 - bv0 + 1;
  std::vector<Hit> corners(static_cast<size_t>((bw + 1) * (bh + 1)));
  for (int j = 0; j <= bh; ++j) {
    for (int i = 0; i <= bw; ++i)
      corners[static_cast<size_t>(j * (bw + 1) + i)] = cast_at(bu0 + i - 0.5, bv0 + j - 0.5);
  }
  const int S = config_.render.robot_supersampling;
  for (int j = 0; j < bh; ++j) {
    const int v = bv0 + j;
    cv::Vec3b* row = out.ptr<cv::Vec3b>(v);
    const float* drow = depth.ptr<float>(v);
    for (int i = 0; i < bw; ++i) {
      const int u = bu0 + i;
      const Hit* h[4] = {&corners[static_cast<size_t>(j * (bw + 1) + i)],
                         &corners[static_cast<size_t>(j * (bw + 1) + i + 1)],
                         &corners[static_cast<size_t>((j + 1) * (bw + 1) + i)],
                         &corners[static_cast<size_t>((j + 1) * (bw + 1) + i + 1)]};
      composite_robot_pixel(h, drow[u], u, v, S, cast_at, row[u]);
    }
  }
}

void Lab::draw_walkers(const CameraData& c, double t0, cv::Mat& out, cv::Mat& depth) const {
  const auto& ap = config_.appearance;
  const int W = c.cfg.width, H = c.cfg.height;
  const Eigen::Vector3d o = c.T_map_camera.translation();
  const Eigen::Matrix3d R = c.T_map_camera.linear();
  const Eigen::Isometry3d T_camera_map = c.T_map_camera.inverse();
  const double t1 = row_exposure_time(ap, t0, H, H);
  const Scene& sc = *scene_;
  for (const auto& w : ap.walkers) {
    Eigen::Vector2d p0, p1;
    const bool in0 = w.position(t0, p0), in1 = w.position(t1, p1);
    if (!in0 && !in1) continue;
    if (!in0) p0 = p1;
    if (!in1) p1 = p0;
    // Image box of the cylinder's bounding box over the frame's readout.
    const double r = w.body.radius_m + (p1 - p0).norm();
    const Eigen::Vector2d mid = (p0 + p1) / 2;
    int bu0 = 0, bv0 = 0, bu1 = W - 1, bv1 = H - 1;
    double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
    bool full = false;
    for (int k = 0; k < 8 && !full; ++k) {
      const Eigen::Vector3d p_camera =
          T_camera_map *
          Eigen::Vector3d(mid.x() + ((k & 1) ? r : -r), mid.y() + ((k & 2) ? r : -r), (k & 4) ? w.body.height_m : 0.0);
      const auto uv = p_camera.z() > 0.05 ? c.pinhole.project(p_camera) : std::nullopt;
      if (!uv) {
        full = true;
        break;
      }
      u0 = std::min(u0, uv->x()), u1 = std::max(u1, uv->x()), v0 = std::min(v0, uv->y()), v1 = std::max(v1, uv->y());
    }
    if (!full) {
      const double margin = 4.0 + 0.05 * std::max(u1 - u0, v1 - v0);
      if (u1 < -margin || v1 < -margin || u0 > W - 1 + margin || v0 > H - 1 + margin) continue;
      bu0 = std::max(0, static_cast<int>(std::floor(u0 - margin)));
      bv0 = std::max(0, static_cast<int>(std::floor(v0 - margin)));
      bu1 = std::min(W - 1, static_cast<int>(std::ceil(u1 + margin)));
      bv1 = std::min(H - 1, static_cast<int>(std::ceil(v1 + margin)));
    }
    cv::parallel_for_(cv::Range(bv0, bv1 + 1), [&](const cv::Range& rows) {
      for (int v = rows.start; v < rows.end; ++v) {
        Cylinder body = w.body;
        if (!w.position(row_exposure_time(ap, t0, v, H), body.centre_m)) continue;
        cv::Vec3b* row = out.ptr<cv::Vec3b>(v);
        float* drow = depth.ptr<float>(v);
        for (int u = bu0; u <= bu1; ++u) {
          const Eigen::Vector2d xy = c.ray_at(u, v);
          if (!xy.allFinite()) continue;
          double s, z;
          Eigen::Vector3d n;
          if (!intersect_cylinder(body, o, R * Eigen::Vector3d(xy.x(), xy.y(), 1.0), s, z, n) || !(s < drow[u]))
            continue;
          drow[u] = static_cast<float>(s);
          row[u] = to_bgr8(body.colour_at(z) * (sc.ambient + sc.diffuse * std::max(0.0, n.dot(sc.light))));
        }
      }
    });
  }
}

void Lab::draw_dynamic(const CameraData& c, double t0, cv::Mat& out) const {
  const auto& ap = config_.appearance;
  const cv::Mat* depth = &c.depth;
  cv::Mat walker_depth;
  if (!ap.walkers.empty()) {
    walker_depth = c.depth.clone();
    draw_walkers(c, t0, out, walker_depth);
    depth = &walker_depth;
  }
  const int H = c.cfg.height;
  if (ap.rolling_shutter_readout_s <= 0.0) {
    if (!config_.one_camera_stretch.blinds(c.cfg.name, t0)) draw_robot(c, robot_.state(t0), out, *depth);
    return;
  }
  // Rolling shutter: bands of rows, each with the robot where it was when that band was exposed
  // (4 rows of 720 at 30 ms: 0.17 ms, 0.17 mm at 1 m/s).
  constexpr int kBand = 4;
  for (int v = 0; v < H; v += kBand) {
    const double tr = row_exposure_time(ap, t0, v + (kBand - 1) / 2.0, H);
    if (!config_.one_camera_stretch.blinds(c.cfg.name, tr))
      draw_robot(c, robot_.state(tr), out, *depth, v, v + kBand - 1);
  }
}

cv::Mat Lab::render(int camera, double t) const {
  const auto& c = cam(camera);
  const auto& rc = config_.render;
  cv::Mat out;
  if (rc.exposure_s > 0.0 && rc.motion_blur_samples > 1) {
    cv::Mat acc(c.image.size(), CV_32FC3, cv::Scalar::all(0));
    for (int k = 0; k < rc.motion_blur_samples; ++k) {
      const double ts = std::max(0.0, t + rc.exposure_s * ((k + 0.5) / rc.motion_blur_samples - 0.5));
      cv::Mat sub = c.image.clone();
      draw_dynamic(c, ts, sub);
      cv::accumulate(sub, acc);
    }
    acc.convertTo(out, CV_8UC3, 1.0 / rc.motion_blur_samples);
  } else {
    out = c.image.clone();
    draw_dynamic(c, t, out);
  }
  if (config_.appearance.enabled()) {
    // The camera's exposure and white balance on the room's light (clipped at 255, as a sensor saturates).
    const Eigen::Vector3d g = camera_gain_bgr(config_.appearance, camera, t, seed_);
    cv::multiply(out, cv::Scalar(g[0], g[1], g[2]), out);
  }
  if (rc.noise_sigma > 0.0) {
    const uint64_t t_us = static_cast<uint64_t>(std::llround(t * 1e6));
    scene_->add_noise(detail::hash(seed_, 0x4eu, static_cast<uint64_t>(camera), t_us), false, out);
  }
  return out;
}

std::vector<uint8_t> Lab::render_jpeg(int camera, double t) const { return encode_jpeg(render(camera, t)); }

FrameEvent Lab::frame_event(int camera, int64_t index) const {
  return sim::frame_event(config_.camera_timing, camera, index, seed_);
}

std::vector<FrameEvent> Lab::frame_schedule(double t0_s, double t1_s) const {
  return sim::frame_schedule(config_.camera_timing, t0_s, t1_s, seed_);
}

// ------------------------------------------------------------------------------------------ stereo
namespace {

// The pair's shared rectified calibration: square pixels, principal point in the image centre, no
// distortion.
camera::CameraCalibration stereo_calibration(const RobotStereoPair& st) {
  camera::CameraCalibration calib;
  calib.width = st.width;
  calib.height = st.height;
  calib.K << st.fx, 0.0, (st.width - 1) / 2.0, 0.0, st.fx, (st.height - 1) / 2.0, 0.0, 0.0, 1.0;
  calib.D = std::vector<double>(5, 0.0);
  calib.set_monocular_projection();
  return calib;
}

}  // namespace

void Lab::render_stereo_view(const camera::CameraCalibration& calib, const geometry::Transform& T_map_opt, cv::Mat& img,
                             cv::Mat* depth) const {
  const auto& st = config_.stereo;
  const Scene& sc = *scene_;
  const int ss = st.supersampling;
  img.create(st.height, st.width, CV_8UC3);
  const Eigen::Matrix3d R = T_map_opt.linear();
  const Eigen::Vector3d o = T_map_opt.translation();
  const double cx = calib.K(0, 2), cy = calib.K(1, 2);
  cv::parallel_for_(cv::Range(0, st.height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      cv::Vec3b* row = img.ptr<cv::Vec3b>(v);
      float* drow = depth ? depth->ptr<float>(v) : nullptr;
      for (int u = 0; u < st.width; ++u) {
        // ss x ss rays on a regular sub-pixel grid; with ss = 1 the one ray is the pixel centre's.
        Eigen::Vector3d acc = Eigen::Vector3d::Zero();
        double centre_depth = 0.0;
        for (int k = 0; k < ss * ss; ++k) {
          const double du = (k % ss + 0.5) / ss - 0.5, dv = (k / ss + 0.5) / ss - 0.5;
          Eigen::Vector3d col;
          double s;
          sc.shade(o, R * Eigen::Vector3d((u + du - cx) / st.fx, (v + dv - cy) / st.fx, 1.0), col, s);
          acc += col;
          centre_depth = s;
        }
        row[u] = to_bgr8(acc / static_cast<double>(ss * ss));
        if (drow && ss == 1) {
          drow[u] = static_cast<float>(centre_depth);
        } else if (drow) {
          Eigen::Vector3d col;
          double s;
          sc.shade(o, R * Eigen::Vector3d((u - cx) / st.fx, (v - cy) / st.fx, 1.0), col, s);
          drow[u] = static_cast<float>(s);
        }
      }
    }
  });
}

StereoFrame Lab::render_stereo(double t, bool with_depth) const {
  const auto& st = config_.stereo;
  if (!st.enabled) throw std::logic_error("sim lab: render_stereo needs config.stereo.enabled");
  StereoFrame f;
  const camera::CameraCalibration calib = stereo_calibration(st);
  f.left = calib;
  f.left.camera_name = "stereo_left";
  f.right = calib;
  f.right.camera_name = "stereo_right";
  f.right.P(0, 3) = -st.fx * st.baseline_m;
  // Optical frame looking along base_link's x: z_opt = x_base, x_opt = -y_base, y_opt = -z_base.
  Eigen::Matrix3d R_base_opt;
  R_base_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  f.T_base_left_optical =
      geometry::make_transform(R_base_opt, Eigen::Vector3d(st.forward_m, st.baseline_m / 2.0, st.height_m));
  const Eigen::Isometry3d T_map_base = robot_.T_map_base(t);
  f.T_map_left_optical = T_map_base * f.T_base_left_optical;
  const Eigen::Isometry3d T_left_right =
      geometry::make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(st.baseline_m, 0, 0));
  const Eigen::Isometry3d T_map_right = f.T_map_left_optical * T_left_right;
  if (with_depth) f.left_depth_m.create(st.height, st.width, CV_32F);
  render_stereo_view(calib, f.T_map_left_optical, f.left_bgr, with_depth ? &f.left_depth_m : nullptr);
  render_stereo_view(calib, T_map_right, f.right_bgr, nullptr);
  if (config_.render.noise_sigma > 0.0) {
    const uint64_t t_us = static_cast<uint64_t>(std::llround(t * 1e6));
    for (int k = 0; k < 2; ++k) {
      cv::Mat& img = k == 0 ? f.left_bgr : f.right_bgr;
      // The right view's noise is the field point-mirrored: two crops of one field at offsets
      // (dx, dy) would make the noise itself a texture that matches at disparity dx wherever
      // the scene is uniform (a real pair's sensor noise is independent).
      scene_->add_noise(detail::hash(seed_, 0x5eu, static_cast<uint64_t>(k), t_us), k == 1, img);
    }
  }
  return f;
}

}  // namespace mcl::sim
