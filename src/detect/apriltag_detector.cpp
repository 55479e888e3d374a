#include "multicam_localization/detect/apriltag_detector.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <utility>

namespace mcl::detect {

namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const std::vector<FamilyEntry>& family_table() {
  static const std::vector<FamilyEntry> table = {
      {"tag36h11", tag36h11_create, tag36h11_destroy},
      {"tag25h9", tag25h9_create, tag25h9_destroy},
      {"tag16h5", tag16h5_create, tag16h5_destroy},
      {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
      {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
      {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
      {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
      {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
      {"tag36h10", tag36h10_create, tag36h10_destroy},
  };
  return table;
}

const FamilyEntry* find_family(const std::string& name) {
  for (const auto& f : family_table())
    if (name == f.name) return &f;
  return nullptr;
}

}  // namespace

std::vector<std::string> apriltag_families() {
  std::vector<std::string> names;
  for (const auto& f : family_table()) names.emplace_back(f.name);
  return names;
}

void validate(const AprilTagParams& p) {
  if (!find_family(p.family)) {
    std::string all;
    for (const auto& n : apriltag_families()) all += (all.empty() ? "" : ", ") + n;
    throw std::invalid_argument("apriltag detector: unknown family '" + p.family + "'; use one of " + all);
  }
  if (!(p.decimate >= 1.0)) throw std::invalid_argument("apriltag detector: decimate must be >= 1");
  if (p.threads < 1) throw std::invalid_argument("apriltag detector: threads must be >= 1");
  if (p.max_bits_corrected < 0 || p.max_bits_corrected > 3)
    throw std::invalid_argument("apriltag detector: max_bits_corrected must lie in 0..3 (memory grows fast beyond)");
  if (!std::isfinite(p.blur_sigma) || !std::isfinite(p.decode_sharpening) || !(p.decode_sharpening >= 0))
    throw std::invalid_argument("apriltag detector: blur_sigma must be finite and decode_sharpening >= 0");
  if (!(p.corner_sigma_px >= 0)) throw std::invalid_argument("apriltag detector: corner_sigma_px must be >= 0");
  if (!(p.small_tag_min_px >= 0) || !(p.small_tag_max_px >= 0) || !std::isfinite(p.small_tag_max_px))
    throw std::invalid_argument(
        "apriltag detector: small_tag_min_px and small_tag_max_px must be >= 0 (max 0: automatic)");
  if (!(p.small_tag_max_area_fraction >= 0 && p.small_tag_max_area_fraction <= 1))
    throw std::invalid_argument("apriltag detector: small_tag_max_area_fraction must lie in [0, 1]");
}

namespace {

struct SmallTagBlob {
  cv::Rect region;   // grown box, full-resolution pixels
  cv::Point centre;  // blob centroid, full-resolution pixels
};

std::vector<SmallTagBlob> small_tag_blobs(const cv::Mat& grey, double decimate, double min_side_px,
                                          double max_side_px) {
  if (grey.empty() || grey.type() != CV_8UC1)
    throw std::invalid_argument("small_tag_regions: expected an 8-bit grey image");
  if (!(decimate >= 1)) throw std::invalid_argument("small_tag_regions: decimate must be >= 1");
  cv::Mat small;
  if (decimate > 1)
    cv::resize(grey, small, cv::Size(), 1 / decimate, 1 / decimate, cv::INTER_AREA);
  else
    small = grey;
  // Dark against the local mean over a window twice the largest tag: a tag's black border and the
  // black bits joined to it form one blob whose box is the tag's.
  int block = 2 * static_cast<int>(std::ceil(max_side_px / decimate)) + 1;
  block = std::max(block, 3);
  cv::Mat dark, labels, stats, centroids;
  cv::adaptiveThreshold(small, dark, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, block, 10);
  const int n = cv::connectedComponentsWithStats(dark, labels, stats, centroids, 8, CV_32S);
  const cv::Rect frame(0, 0, grey.cols, grey.rows);
  std::vector<SmallTagBlob> blobs;
  for (int i = 1; i < n; ++i) {
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const double side_px = std::max(w, h) * decimate;
    // A tilted or foreshortened tag's box is up to ~1.4x its side, a blurred one smaller.
    if (side_px < 0.7 * min_side_px || side_px > 1.5 * max_side_px) continue;
    if (std::max(w, h) > 2.5 * std::min(w, h)) continue;
    if (stats.at<int>(i, cv::CC_STAT_AREA) < 0.25 * w * h) continue;
    cv::Rect box(static_cast<int>(stats.at<int>(i, cv::CC_STAT_LEFT) * decimate),
                 static_cast<int>(stats.at<int>(i, cv::CC_STAT_TOP) * decimate),
                 static_cast<int>(std::ceil(w * decimate)), static_cast<int>(std::ceil(h * decimate)));
    // Room for the white border and the quad search around the tag.
    const int margin = std::max(box.width, box.height) / 2 + 4;
    box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) & frame;
    if (box.area() > 0)
      blobs.push_back({box, cv::Point(static_cast<int>(centroids.at<double>(i, 0) * decimate),
                                      static_cast<int>(centroids.at<double>(i, 1) * decimate))});
  }
  return blobs;
}

// The blobs' regions whose centre lies in no box of `skip` (a found tag's box may overlap a tilted
// neighbour's: the centre tells them apart), merged where they overlap so that no tag is searched
// (and reported) twice.
std::vector<cv::Rect> merge_regions(const std::vector<SmallTagBlob>& blobs, const std::vector<cv::Rect>& skip) {
  std::vector<cv::Rect> regions;
  for (const auto& b : blobs)
    if (std::none_of(skip.begin(), skip.end(), [&](const cv::Rect& s) { return s.contains(b.centre); }))
      regions.push_back(b.region);
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < regions.size() && !merged; ++a)
      for (size_t b = a + 1; b < regions.size(); ++b)
        if ((regions[a] & regions[b]).area() > 0) {
          regions[a] |= regions[b];
          regions.erase(regions.begin() + static_cast<std::ptrdiff_t>(b));
          merged = true;
          break;
        }
  }
  return regions;
}

double area_fraction(const std::vector<cv::Rect>& regions, const cv::Mat& image) {
  double area = 0;
  for (const auto& r : regions) area += r.area();
  return area / (static_cast<double>(image.cols) * image.rows);
}

}  // namespace

std::vector<cv::Rect> small_tag_regions(const cv::Mat& grey, double decimate, double min_side_px, double max_side_px,
                                        const std::vector<cv::Rect>& skip) {
  return merge_regions(small_tag_blobs(grey, decimate, min_side_px, max_side_px), skip);
}

struct AprilTagDetector::Impl {
  const FamilyEntry* entry = nullptr;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) entry->destroy(family);
  }
};

AprilTagDetector::AprilTagDetector(AprilTagParams params) : params_(std::move(params)), impl_(new Impl) {
  validate(params_);
  impl_->entry = find_family(params_.family);
  impl_->family = impl_->entry->create();
  impl_->detector = apriltag_detector_create();
  if (!impl_->family || !impl_->detector) throw std::runtime_error("apriltag detector: libapriltag allocation failed");
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, params_.max_bits_corrected);
  impl_->detector->quad_decimate = static_cast<float>(params_.decimate);
  impl_->detector->quad_sigma = static_cast<float>(params_.blur_sigma);
  impl_->detector->nthreads = params_.threads;
  impl_->detector->refine_edges = params_.refine_edges;
  impl_->detector->decode_sharpening = params_.decode_sharpening;
}

AprilTagDetector::~AprilTagDetector() = default;

AprilTagDetector::PassStats AprilTagDetector::last_pass_stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

namespace {

// The integer pixel box around a tag's corners (one pixel beyond the maximum).
cv::Rect tag_box(const Observation& o) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& c : o.corners)
    x0 = std::min(x0, c.x()), y0 = std::min(y0, c.y()), x1 = std::max(x1, c.x()), y1 = std::max(y1, c.y());
  return cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                  cv::Point(static_cast<int>(std::ceil(x1)) + 1, static_cast<int>(std::ceil(y1)) + 1));
}

// A tag's side in pixels: the square root of its corners' area (shoelace), whatever its rotation.
double tag_side_px(const Observation& o) {
  double twice_area = 0;
  for (size_t k = 0; k < o.corners.size(); ++k) {
    const auto& p = o.corners[k];
    const auto& q = o.corners[(k + 1) % o.corners.size()];
    twice_area += p.x() * q.y() - q.x() * p.y();
  }
  return std::sqrt(std::abs(twice_area) / 2);
}

}  // namespace

void AprilTagDetector::run_pass(const cv::Mat& grey, const cv::Rect& roi, std::vector<Observation>& out) const {
  const double centre_var = params_.corner_sigma_px * params_.corner_sigma_px / 4.0;
  const cv::Mat crop = grey(roi);
  image_u8_t im{crop.cols, crop.rows, static_cast<int32_t>(crop.step[0]), crop.data};
  zarray_t* detections = apriltag_detector_detect(impl_->detector, &im);
  if (!detections) throw std::runtime_error("apriltag detector: libapriltag returned no result (out of memory?)");
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(detections, i, &det);
    if (det->decision_margin < params_.min_decision_margin) continue;
    Observation o;
    o.label = det->id;
    o.class_name = params_.family;
    // libapriltag puts pixel centres at +0.5 (origin at the image's outer corner); ours, like
    // OpenCV's and CameraInfo's, are at integers (test_apriltag_detector measures this on renders).
    o.pixel = Eigen::Vector2d(det->c[0] - 0.5 + roi.x, det->c[1] - 0.5 + roi.y);
    o.covariance_px2 = centre_var * Eigen::Matrix2d::Identity();
    for (const auto& p : det->p) o.corners.emplace_back(p[0] - 0.5 + roi.x, p[1] - 0.5 + roi.y);
    o.score = std::clamp(det->decision_margin / 100.0, 0.0, 1.0);
    out.push_back(std::move(o));
  }
  apriltag_detections_destroy(detections);
}

void AprilTagDetector::detect_with_small_tag_pass(const cv::Mat& grey, std::vector<Observation>& observations) const {
  const cv::Rect frame(0, 0, grey.cols, grey.rows);
  const double max_side_px = params_.small_tag_max_px > 0 ? params_.small_tag_max_px : 24 * params_.decimate;
  const auto blobs = small_tag_blobs(grey, params_.decimate, params_.small_tag_min_px, max_side_px);
  const auto all_regions = merge_regions(blobs, {});
  const double all_fraction = area_fraction(all_regions, grey);
  struct DecimateGuard {
    apriltag_detector_t* td;
    float decimate;
    ~DecimateGuard() { td->quad_decimate = decimate; }
  } guard{impl_->detector, static_cast<float>(params_.decimate)};
  // Where the regions would cover most of the image, one full-resolution pass is cheaper than both.
  if (all_fraction > params_.small_tag_max_area_fraction) {
    stats_.full_image_fallback = true;
    stats_.regions = all_regions.size();
    stats_.region_area_fraction = all_fraction;
    impl_->detector->quad_decimate = 1.0f;
    run_pass(grey, frame, observations);
    return;
  }
  run_pass(grey, frame, observations);
  // Small tags the first pass found are searched again too: its corners on them are poor (1.5 px
  // on a 12 px tag, against 0.3 px at full resolution).
  std::vector<cv::Rect> found;
  for (const auto& o : observations)
    if (tag_side_px(o) > 12 * params_.decimate) found.push_back(tag_box(o));
  const auto regions = merge_regions(blobs, found);
  stats_.regions = regions.size();
  stats_.region_area_fraction = area_fraction(regions, grey);
  std::vector<Observation> second;
  impl_->detector->quad_decimate = 1.0f;
  for (const auto& r : regions) run_pass(grey, r, second);
  // A tag of the first pass seen again (same id, centre within its own size) is kept once, with the
  // full-resolution result.
  for (auto& o : second) {
    const auto known = std::find_if(observations.begin(), observations.end(), [&](const Observation& f) {
      if (f.label != o.label) return false;
      const cv::Rect box = tag_box(f);
      return (f.pixel - o.pixel).norm() < 0.5 * std::max(box.width, box.height);
    });
    if (known != observations.end()) {
      *known = std::move(o);
      ++stats_.refined_tags;
      continue;
    }
    observations.push_back(std::move(o));
    ++stats_.added_tags;
  }
}

ObservationSet AprilTagDetector::detect(const cv::Mat& image) const {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("apriltag detector: expected a non-empty 8-bit grey or BGR image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;  // libapriltag reads with a stride: no copy needed for a ROI or padded Mat

  ObservationSet set;
  set.detector = "apriltag";
  set.image_width = image.cols;
  set.image_height = image.rows;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_ = PassStats{};
    if (!params_.small_tag_pass || params_.decimate <= 1)
      run_pass(grey, cv::Rect(0, 0, grey.cols, grey.rows), set.observations);
    else
      detect_with_small_tag_pass(grey, set.observations);
  }
  std::sort(set.observations.begin(), set.observations.end(),
            [](const Observation& a, const Observation& b) { return a.label < b.label; });
  return set;
}

std::vector<TagPose> estimate_tag_poses(const ObservationSet& tags, const camera::PinholeCamera& camera,
                                        double tag_size_m) {
  if (!(tag_size_m > 0)) throw std::invalid_argument("estimate_tag_poses: tag_size_m must be > 0");
  const double h = tag_size_m / 2;
  // IPPE_SQUARE's required object points, which are also libapriltag's corner order.
  const std::vector<cv::Point3d> object = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  cv::Mat K;
  cv::eigen2cv(camera.K(), K);
  const std::vector<double> D = camera.distortion().to_vector();
  std::vector<TagPose> poses;
  for (const auto& o : tags.observations) {
    if (o.corners.size() != 4) continue;
    std::vector<cv::Point2d> image;
    for (const auto& c : o.corners) image.emplace_back(c.x(), c.y());
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object, image, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE_SQUARE)) continue;
    std::vector<cv::Point2d> reprojected;
    cv::projectPoints(object, rvec, tvec, K, D, reprojected);
    double sum = 0;
    for (size_t k = 0; k < 4; ++k) sum += std::pow(cv::norm(reprojected[k] - image[k]), 2);
    TagPose pose;
    pose.id = o.label;
    const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
    const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    pose.T_camera_tag = geometry::make_transform(geometry::rotation_from_rodrigues(r), t);
    pose.reprojection_rms_px = std::sqrt(sum / 4);
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace mcl::detect
