#include "multicam_localization/detect/blob_detector.hpp"

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace mcl::detect {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Hue shifted so that the class's range is contiguous (its centre maps to 90), so mean and standard
// deviation are meaningful for ranges that wrap through 0.
int shifted_hue(int h, const ColourClass& c) {
  const int width = c.hue_min <= c.hue_max ? c.hue_max - c.hue_min : c.hue_max + 180 - c.hue_min;
  const int centre = (c.hue_min + width / 2) % 180;
  return ((h - centre + 90) % 180 + 180) % 180;
}

cv::Mat rough_mask(const cv::Mat& hsv, const ColourClass& c) {
  cv::Mat mask;
  if (c.hue_min <= c.hue_max) {
    cv::inRange(hsv, cv::Scalar(c.hue_min, c.sat_min, c.val_min), cv::Scalar(c.hue_max, c.sat_max, c.val_max), mask);
  } else {
    cv::Mat low, high;
    cv::inRange(hsv, cv::Scalar(c.hue_min, c.sat_min, c.val_min), cv::Scalar(179, c.sat_max, c.val_max), high);
    cv::inRange(hsv, cv::Scalar(0, c.sat_min, c.val_min), cv::Scalar(c.hue_max, c.sat_max, c.val_max), low);
    cv::bitwise_or(low, high, mask);
  }
  return mask;
}

struct Blob {
  int label;
  Eigen::Vector2d centroid;  // working-image px
  Eigen::Matrix2d cov;       // working-image px^2
  double area;               // working-image px^2
  double score;
};

// |mask & disc| / |mask | disc| for the disc of area `area` centred at c; mask is the blob's filled
// mask in its bounding box whose top-left is `origin`.
double circularity(const cv::Mat& mask, cv::Point origin, const Eigen::Vector2d& c, double area) {
  const double r = std::sqrt(area / kPi);
  const double r2 = r * r;
  long inter = 0, blob = 0, disc = 0;
  const int x0 = std::min(origin.x, static_cast<int>(std::floor(c.x() - r)) - 1);
  const int y0 = std::min(origin.y, static_cast<int>(std::floor(c.y() - r)) - 1);
  const int x1 = std::max(origin.x + mask.cols, static_cast<int>(std::ceil(c.x() + r)) + 2);
  const int y1 = std::max(origin.y + mask.rows, static_cast<int>(std::ceil(c.y() + r)) + 2);
  for (int y = y0; y < y1; ++y) {
    const int my = y - origin.y;
    const uchar* row = (my >= 0 && my < mask.rows) ? mask.ptr<uchar>(my) : nullptr;
    const double dy = y - c.y();
    for (int x = x0; x < x1; ++x) {
      const int mx = x - origin.x;
      const bool in_blob = row && mx >= 0 && mx < mask.cols && row[mx];
      const double dx = x - c.x();
      const bool in_disc = dx * dx + dy * dy <= r2;
      inter += (in_blob && in_disc);
      blob += in_blob;
      disc += in_disc;
    }
  }
  const long uni = blob + disc - inter;
  return uni > 0 ? static_cast<double>(inter) / static_cast<double>(uni) : 0.0;
}

// Sub-pixel centroid from the blob's edge, independent of its shading and of how sharp the image
// is. A threshold (the HSV range, the z cut) places the boundary of a blurred edge where the mix of
// blob and background crosses it, which depends on the local contrast: on a shaded sphere the dark
// side loses more pixels than the lit side, and after JPEG (4:2:0 chroma, heavy quantization) the
// centroid moves 0.2-0.6 px towards the light (measured on sim_lab, README "detect"). Here each
// pixel near the edge is unmixed instead: pixel = u * albedo + (1 - alpha) * background with the
// blob's colour direction `albedo`, the local background colour b (sampled just outside the edge
// on the same ray) and an unknown shading u; solved as p - b = u albedo - alpha b (least squares).
// alpha is linear in the image, so a blur (lens, chroma subsampling, JPEG) moves coverage around
// without changing its integral: along each ray from the centroid, edge radius = ra + integral of
// alpha over [ra, rb]. The centroid is the area centroid of the polygon of edge points. Rays whose
// background is too close to the blob's colour (or black) keep the mask's edge; when fewer than half
// the rays can be unmixed, or the blob is too small for the band, the mask centroid is kept.
struct EdgeRefinement {
  Eigen::Vector2d centroid;  // working-image px (relative to the region `bgr`)
};

// The blob's colour direction: mean BGR of its interior (shading scales it, keeps the direction;
// the edge pixels, mixed with the background, are left out).
std::optional<Eigen::Vector3d> blob_albedo(const cv::Mat& bgr, const cv::Mat& filled, cv::Point filled_tl) {
  cv::Mat interior;
  cv::erode(filled, interior, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  if (cv::countNonZero(interior) < 5) interior = filled;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  long count = 0;
  for (int y = 0; y < filled.rows; ++y) {
    const uchar* m = interior.ptr<uchar>(y);
    const cv::Vec3b* px = bgr.ptr<cv::Vec3b>(y + filled_tl.y) + filled_tl.x;
    for (int x = 0; x < filled.cols; ++x)
      if (m[x]) mean += Eigen::Vector3d(px[x][0], px[x][1], px[x][2]), ++count;
  }
  if (count == 0 || mean.norm() <= 0) return std::nullopt;
  return mean.normalized();
}

// Bilinear BGR at (x, y); false outside the image.
bool sample_bgr(const cv::Mat& bgr, double x, double y, Eigen::Vector3d& out) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= bgr.cols || y0 + 1 >= bgr.rows) return false;
  const double fx = x - x0, fy = y - y0;
  const cv::Vec3b* r0 = bgr.ptr<cv::Vec3b>(y0) + x0;
  const cv::Vec3b* r1 = bgr.ptr<cv::Vec3b>(y0 + 1) + x0;
  for (int c = 0; c < 3; ++c)
    out[c] = (1 - fy) * ((1 - fx) * r0[0][c] + fx * r0[1][c]) + fy * ((1 - fx) * r1[0][c] + fx * r1[1][c]);
  return true;
}

// The mask's moment ellipse {p : (p - centre)^T Q (p - centre) <= 1} (a uniform ellipse has second
// moments a^2/4, b^2/4 on its axes): the first guess of the edge on each ray, smoother than the
// mask's jagged boundary.
struct MomentEllipse {
  Eigen::Vector2d centre;
  Eigen::Matrix2d Q;
};
std::optional<MomentEllipse> moment_ellipse(const cv::Mat& filled, cv::Point filled_tl) {
  const cv::Moments mom = cv::moments(filled, true);
  if (!(mom.m00 > 0)) return std::nullopt;
  const Eigen::Vector2d centre(filled_tl.x + mom.m10 / mom.m00, filled_tl.y + mom.m01 / mom.m00);
  Eigen::Matrix2d second;
  second << mom.mu20, mom.mu11, mom.mu11, mom.mu02;
  second /= mom.m00;
  if (!(second.determinant() > 1e-9)) return std::nullopt;
  return MomentEllipse{centre, (4.0 * second).inverse()};
}

// Edge radius on the ray c + r dir by unmixing over [r0 - band, r0 + band] (see
// refine_centroid_on_edge); nullopt when the ray cannot be unmixed.
std::optional<double> unmix_edge(const cv::Mat& bgr, const Eigen::Vector3d& albedo, const Eigen::Vector2d& c,
                                 const Eigen::Vector2d& dir, double r0, double band) {
  const double ra = r0 - band, rb = r0 + band, step = 0.25;
  if (ra < 0.5) return std::nullopt;
  Eigen::Vector3d b = Eigen::Vector3d::Zero(), p;
  int nb = 0;
  for (double r = rb; r <= rb + 1.5 + 1e-9; r += step, ++nb) {
    const Eigen::Vector2d q = c + r * dir;
    if (!sample_bgr(bgr, q.x(), q.y(), p)) return std::nullopt;
    b += p;
  }
  b /= nb;
  // Unmixing needs the background's colour to differ from the blob's direction (and not black).
  const double cos_ab = albedo.dot(b) / std::max(1e-9, b.norm());
  if (b.norm() < 10.0 || 1.0 - cos_ab * cos_ab < 0.01) return std::nullopt;
  Eigen::Matrix<double, 3, 2> M;
  M.col(0) = albedo;
  M.col(1) = -b;
  const Eigen::Matrix2d normal = M.transpose() * M;
  const Eigen::RowVector3d alpha_row = (normal.inverse() * M.transpose()).row(1);
  double covered = 0;
  for (double r = ra + step / 2; r < rb; r += step) {
    const Eigen::Vector2d q = c + r * dir;
    if (!sample_bgr(bgr, q.x(), q.y(), p)) return std::nullopt;
    covered += alpha_row.dot(p - b) * step;
  }
  // A sane edge lies inside the band; otherwise (a neighbour, a highlight) the ray is not used.
  if (!(covered > 0 && covered < 2 * band)) return std::nullopt;
  return ra + covered;
}

// Area centroid of a closed polygon (shoelace); nullopt for a degenerate one.
std::optional<Eigen::Vector2d> polygon_centroid(const std::vector<Eigen::Vector2d>& edge) {
  const size_t n = edge.size();
  double area2 = 0, cx = 0, cy = 0;  // twice the signed area and the centroid sums
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = edge[i];
    const Eigen::Vector2d& b = edge[(i + 1) % n];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area2 += cross;
    cx += (a.x() + b.x()) * cross;
    cy += (a.y() + b.y()) * cross;
  }
  if (!(std::abs(area2) > 0)) return std::nullopt;
  return Eigen::Vector2d(cx / (3 * area2), cy / (3 * area2));
}

std::optional<EdgeRefinement> refine_centroid_on_edge(const cv::Mat& bgr, const cv::Mat& filled, cv::Point filled_tl,
                                                      const Eigen::Vector2d& centroid, double band) {
  const auto albedo = blob_albedo(bgr, filled, filled_tl);
  if (!albedo) return std::nullopt;
  const auto ellipse = moment_ellipse(filled, filled_tl);
  if (!ellipse) return std::nullopt;
  const Eigen::Matrix2d& Q = ellipse->Q;
  const double r_equiv = std::sqrt(static_cast<double>(cv::countNonZero(filled)) / kPi);
  const int n_rays = std::clamp(static_cast<int>(std::ceil(2 * kPi * r_equiv)), 32, 360);
  std::vector<Eigen::Vector2d> edge(n_rays);
  int unmixed = 0;
  for (int i = 0; i < n_rays; ++i) {
    const double th = 2 * kPi * i / n_rays, dx = std::cos(th), dy = std::sin(th);
    // The moment ellipse's edge on this ray.
    const Eigen::Vector2d d(dx, dy), w = centroid - ellipse->centre;
    const double qa = d.dot(Q * d), qb = d.dot(Q * w), qc = w.dot(Q * w) - 1.0;
    if (!(qc < 0)) return std::nullopt;  // the ray origin is outside the blob
    const double r_mask = (-qb + std::sqrt(qb * qb - qa * qc)) / qa;
    if (r_mask - band < 1.0) return std::nullopt;  // too small for the band: the mask centroid stands
    // Two passes: the second band is centred on the first pass's edge (the mask's edge may sit a
    // pixel or two inside on the dark side, which would leave blob colour in the background sample).
    double r_edge = r_mask;
    bool unmixed_ray = false;
    for (int pass = 0; pass < 2; ++pass) {
      const auto e = unmix_edge(bgr, *albedo, centroid, d, pass == 0 ? r_mask : r_edge, band);
      if (!e) break;
      r_edge = *e;
      unmixed_ray = true;
    }
    unmixed += unmixed_ray;
    edge[i] = centroid + r_edge * Eigen::Vector2d(dx, dy);
  }
  if (2 * unmixed < n_rays) return std::nullopt;
  const auto c = polygon_centroid(edge);
  if (!c) return std::nullopt;
  return EdgeRefinement{*c};
}

// Mean and standard deviation of one component's hue (shifted, see shifted_hue) and saturation.
struct ComponentSpread {
  double mean_h, mean_s, sd_h, sd_s;
};

// `labels` and `hsv_box` are the component's bounding box, k its label.
ComponentSpread component_spread(const cv::Mat& labels, const cv::Mat& hsv_box, int k, const ColourClass& cls) {
  double sum_h = 0, sum_s = 0, sum_hh = 0, sum_ss = 0;
  long count = 0;
  for (int y = 0; y < hsv_box.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const cv::Vec3b* px = hsv_box.ptr<cv::Vec3b>(y);
    for (int x = 0; x < hsv_box.cols; ++x) {
      if (l[x] != k) continue;
      const double h = shifted_hue(px[x][0], cls), s = px[x][1];
      sum_h += h, sum_s += s, sum_hh += h * h, sum_ss += s * s;
      ++count;
    }
  }
  ComponentSpread spread;
  spread.mean_h = sum_h / count;
  spread.mean_s = sum_s / count;
  // A floor of one quantization level keeps a perfectly uniform blob from rejecting itself.
  spread.sd_h = std::max(1.0, std::sqrt(std::max(0.0, sum_hh / count - spread.mean_h * spread.mean_h)));
  spread.sd_s = std::max(1.0, std::sqrt(std::max(0.0, sum_ss / count - spread.mean_s * spread.mean_s)));
  return spread;
}

// The component's pixels within p.z standard deviations of its mean hue and saturation (all of
// them when p.z <= 0), as a mask of its bounding box.
cv::Mat refined_component_mask(const cv::Mat& labels, const cv::Mat& hsv_box, int k, const ColourClass& cls,
                               const BlobDetectorParams& p) {
  const ComponentSpread spread = component_spread(labels, hsv_box, k, cls);
  cv::Mat refined = cv::Mat::zeros(hsv_box.size(), CV_8U);
  for (int y = 0; y < hsv_box.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const cv::Vec3b* px = hsv_box.ptr<cv::Vec3b>(y);
    uchar* r = refined.ptr<uchar>(y);
    for (int x = 0; x < hsv_box.cols; ++x) {
      if (l[x] != k) continue;
      const bool keep = p.z <= 0 || (std::abs(shifted_hue(px[x][0], cls) - spread.mean_h) <= p.z * spread.sd_h &&
                                     std::abs(px[x][1] - spread.mean_s) <= p.z * spread.sd_s);
      r[x] = keep ? 255 : 0;
    }
  }
  return refined;
}

// The centroid `start` (px in `bgr`) refined on the blob's edge twice, the second time from the
// first refined centroid; `refined` says whether either pass succeeded.
Eigen::Vector2d edge_refined_centroid(const cv::Mat& bgr, const cv::Mat& filled, cv::Point filled_tl,
                                      const Eigen::Vector2d& start, double edge_band, bool& refined) {
  Eigen::Vector2d c = start;
  for (int it = 0; it < 2; ++it)
    if (const auto r = refine_centroid_on_edge(bgr, filled, filled_tl, c, edge_band)) {
      c = r->centroid;
      refined = true;
    }
  return c;
}

// Detects the blobs of one class in `hsv` (a working image, possibly a ROI of a reduced image).
// Areas and sigmas are in working-image pixels.
void detect_class(const cv::Mat& bgr, const cv::Mat& hsv, const ColourClass& cls, const BlobDetectorParams& p,
                  double min_area, double max_area, double edge_sigma, double edge_band, cv::Point offset,
                  std::vector<Blob>& out) {
  const cv::Mat rough = rough_mask(hsv, cls);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(rough, labels, stats, centroids, 8, CV_32S);
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) < min_area) continue;  // refinement only removes pixels
    const cv::Rect box(stats.at<int>(k, cv::CC_STAT_LEFT), stats.at<int>(k, cv::CC_STAT_TOP),
                       stats.at<int>(k, cv::CC_STAT_WIDTH), stats.at<int>(k, cv::CC_STAT_HEIGHT));
    if (p.reject_truncated &&
        (box.x == 0 || box.y == 0 || box.x + box.width == rough.cols || box.y + box.height == rough.rows))
      continue;  // cut off by the border: a biased centroid
    cv::Mat refined_mask = refined_component_mask(labels(box), hsv(box), k, cls, p);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(refined_mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    for (size_t c = 0; c < contours.size(); ++c) {
      const cv::Rect cbox = cv::boundingRect(contours[c]);
      // Filled contour: holes (a specular highlight the refinement removed) count as blob.
      cv::Mat filled = cv::Mat::zeros(cbox.size(), CV_8U);
      cv::drawContours(filled, contours, static_cast<int>(c), cv::Scalar(255), cv::FILLED, cv::LINE_8, cv::noArray(), 0,
                       -cbox.tl());
      const cv::Moments m = cv::moments(filled, true);
      const double area = m.m00;
      if (area < min_area || (max_area > 0 && area > max_area)) continue;
      const Eigen::Vector2d centroid_box(m.m10 / m.m00, m.m01 / m.m00);
      const Eigen::Vector2d centroid = centroid_box + Eigen::Vector2d(cbox.x, cbox.y);
      const double score = circularity(filled, cv::Point(0, 0), centroid_box, area);
      if (score < (cls.circularity_min >= 0 ? cls.circularity_min : p.circularity_min)) continue;
      Blob b;
      b.label = cls.label;
      b.centroid = centroid;
      bool refined = false;
      if (p.edge_refinement) {
        const Eigen::Vector2d c_region = edge_refined_centroid(
            bgr, filled, cbox.tl() + box.tl(), centroid + Eigen::Vector2d(box.x, box.y), edge_band, refined);
        b.centroid = c_region - Eigen::Vector2d(box.x, box.y);
      }
      b.centroid += Eigen::Vector2d(box.x + offset.x, box.y + offset.y);
      // The unmixed edge has no pixel quantization (sub-pixel by construction): only the noise term.
      b.cov = centroid_covariance(contours[c], centroid, area, edge_sigma, !refined);
      b.area = area;
      b.score = score;
      out.push_back(b);
    }
  }
}

// Replaces centroids of the same class closer than `distance` by their mean (greedy clusters).
std::vector<Blob> merge_duplicates(std::vector<Blob> blobs, double distance) {
  std::vector<Blob> merged;
  std::vector<bool> used(blobs.size(), false);
  for (size_t i = 0; i < blobs.size(); ++i) {
    if (used[i]) continue;
    std::vector<size_t> group{i};
    used[i] = true;
    for (size_t j = i + 1; j < blobs.size(); ++j) {
      if (!used[j] && blobs[j].label == blobs[i].label && (blobs[j].centroid - blobs[i].centroid).norm() < distance) {
        group.push_back(j);
        used[j] = true;
      }
    }
    Blob b = blobs[i];
    if (group.size() > 1) {
      b.centroid.setZero();
      b.cov.setZero();
      b.area = 0;
      b.score = 0;
      for (size_t g : group) {
        b.centroid += blobs[g].centroid;
        b.cov += blobs[g].cov;  // mean of the covariances: the pieces are not independent
        b.area = std::max(b.area, blobs[g].area);
        b.score = std::max(b.score, blobs[g].score);
      }
      b.centroid /= static_cast<double>(group.size());
      b.cov /= static_cast<double>(group.size());
    }
    merged.push_back(b);
  }
  return merged;
}

}  // namespace

void validate(const BlobDetectorParams& p) {
  if (p.classes.empty()) throw std::invalid_argument("blob detector: no colour class given; add at least one");
  for (const auto& c : p.classes) {
    const std::string who = "blob detector: class '" + c.class_name + "': ";
    if (c.class_name.empty()) throw std::invalid_argument("blob detector: every colour class needs a class_name");
    if (c.hue_min < 0 || c.hue_min > 179 || c.hue_max < 0 || c.hue_max > 179)
      throw std::invalid_argument(who + "hue bounds must lie in 0..179 (OpenCV 8-bit HSV, degrees / 2)");
    if (c.sat_min < 0 || c.sat_max > 255 || c.sat_min > c.sat_max)
      throw std::invalid_argument(who + "saturation bounds must satisfy 0 <= sat_min <= sat_max <= 255");
    if (c.val_min < 0 || c.val_max > 255 || c.val_min > c.val_max)
      throw std::invalid_argument(who + "value bounds must satisfy 0 <= val_min <= val_max <= 255");
    if (c.min_area_px2 >= 0 && c.min_area_px2 < 1)
      throw std::invalid_argument(who + "min_area_px2 must be >= 1 (or < 0: the detector's)");
    if (!(c.circularity_min <= 1))
      throw std::invalid_argument(who + "circularity_min must be <= 1 (< 0: the detector's)");
  }
  if (!(p.min_area_px2 >= 1)) throw std::invalid_argument("blob detector: min_area_px2 must be >= 1");
  if (p.max_area_px2 < 0 || (p.max_area_px2 > 0 && p.max_area_px2 < p.min_area_px2))
    throw std::invalid_argument("blob detector: max_area_px2 must be 0 (no limit) or >= min_area_px2");
  if (!(p.circularity_min >= 0 && p.circularity_min <= 1))
    throw std::invalid_argument("blob detector: circularity_min (t) must lie in [0, 1]");
  if (!(p.merge_distance_px >= 0)) throw std::invalid_argument("blob detector: merge_distance_px must be >= 0");
  if (!(p.edge_sigma_px >= 0)) throw std::invalid_argument("blob detector: edge_sigma_px must be >= 0");
  if (!(p.edge_band_px >= 2 && p.edge_band_px <= 50))
    throw std::invalid_argument("blob detector: edge_band_px must lie in [2, 50] (full-resolution px)");
  if (!std::isfinite(p.z)) throw std::invalid_argument("blob detector: z must be finite");
  for (const auto& r : p.rois)
    if (r.width <= 0 || r.height <= 0) throw std::invalid_argument("blob detector: every ROI needs a positive size");
}

BlobDetector::BlobDetector(BlobDetectorParams params) : params_(std::move(params)) { validate(params_); }

ObservationSet BlobDetector::detect(const cv::Mat& bgr) const {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("blob detector: expected a non-empty 8-bit BGR image (CV_8UC3)");
  if (!params_.half_resolution) return detect_reduced(bgr, 1, bgr.size());
  // INTER_AREA with an exact factor 2 averages each 2x2 block: reduced pixel i is centred at
  // full-resolution 2i + 0.5, which detect_reduced accounts for.
  cv::Mat half;
  cv::resize(bgr(cv::Rect(0, 0, bgr.cols & ~1, bgr.rows & ~1)), half, cv::Size(bgr.cols / 2, bgr.rows / 2), 0, 0,
             cv::INTER_AREA);
  return detect_reduced(half, 2, bgr.size());
}

ObservationSet BlobDetector::detect_reduced(const cv::Mat& reduced, int factor, cv::Size full_size) const {
  if (reduced.empty() || reduced.type() != CV_8UC3)
    throw std::invalid_argument("blob detector: expected a non-empty 8-bit BGR image (CV_8UC3)");
  if (factor < 1) throw std::invalid_argument("blob detector: reduction factor must be >= 1");
  const double f = factor, f2 = f * f;
  cv::Mat hsv;
  cv::cvtColor(reduced, hsv, cv::COLOR_BGR2HSV);

  // Regions in working pixels.
  const cv::Rect whole(0, 0, reduced.cols, reduced.rows);
  std::vector<cv::Rect> regions;
  if (params_.rois.empty()) {
    regions.push_back(whole);
  } else {
    for (const auto& r : params_.rois) {
      const int x0 = r.x / factor, y0 = r.y / factor;
      const int x1 = (r.x + r.width + factor - 1) / factor, y1 = (r.y + r.height + factor - 1) / factor;
      const cv::Rect w = cv::Rect(x0, y0, x1 - x0, y1 - y0) & whole;
      if (w.area() > 0) regions.push_back(w);
    }
  }

  std::vector<Blob> blobs;
  for (const auto& region : regions) {
    const cv::Mat hsv_region = hsv(region), bgr_region = reduced(region);
    for (const auto& cls : params_.classes)
      detect_class(bgr_region, hsv_region, cls, params_,
                   (cls.min_area_px2 >= 0 ? cls.min_area_px2 : params_.min_area_px2) / f2, params_.max_area_px2 / f2,
                   params_.edge_sigma_px / f, std::max(2.0, params_.edge_band_px / f), region.tl(), blobs);
  }
  blobs = merge_duplicates(std::move(blobs), params_.merge_distance_px / f);

  ObservationSet set;
  set.detector = "blob";
  set.image_width = full_size.width;
  set.image_height = full_size.height;
  for (const auto& b : blobs) {
    Observation o;
    o.label = b.label;
    for (const auto& c : params_.classes)
      if (c.label == b.label) o.class_name = c.class_name;
    o.pixel = f * b.centroid + Eigen::Vector2d::Constant((f - 1) / 2);
    o.covariance_px2 = f2 * b.cov;
    o.score = b.score;
    o.area_px2 = f2 * b.area;
    set.observations.push_back(o);
  }
  std::sort(set.observations.begin(), set.observations.end(), [](const Observation& a, const Observation& b) {
    if (a.label != b.label) return a.label < b.label;
    if (a.pixel.y() != b.pixel.y()) return a.pixel.y() < b.pixel.y();
    return a.pixel.x() < b.pixel.x();
  });
  return set;
}

Eigen::Matrix2d centroid_covariance(const std::vector<cv::Point>& contour, const Eigen::Vector2d& centroid,
                                    double area_px2, double edge_sigma_px, bool quantization) {
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
  const size_t n = contour.size();
  if (n == 0 || area_px2 <= 0) return S;
  if (n == 1) {  // a single pixel: its four unit edges
    const Eigen::Vector2d d(contour[0].x - centroid.x(), contour[0].y - centroid.y());
    S = 4.0 * d * d.transpose() + Eigen::Matrix2d::Identity();
  }
  for (size_t i = 0; n > 1 && i < n; ++i) {
    const cv::Point& a = contour[i];
    const cv::Point& b = contour[(i + 1) % n];
    const Eigen::Vector2d m(0.5 * (a.x + b.x) - centroid.x(), 0.5 * (a.y + b.y) - centroid.y());
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    S += len * m * m.transpose();
  }
  const double v = (quantization ? 1.0 / 12.0 : 0.0) + edge_sigma_px * edge_sigma_px;
  return v / (area_px2 * area_px2) * S;
}

}  // namespace mcl::detect
