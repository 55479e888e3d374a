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

ObservationSet AprilTagDetector::detect(const cv::Mat& image) const {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("apriltag detector: expected a non-empty 8-bit grey or BGR image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;  // libapriltag reads with a stride: no copy needed for a ROI or padded Mat
  image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step[0]), grey.data};

  ObservationSet set;
  set.detector = "apriltag";
  set.image_width = image.cols;
  set.image_height = image.rows;
  const double centre_var = params_.corner_sigma_px * params_.corner_sigma_px / 4.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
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
      o.pixel = Eigen::Vector2d(det->c[0] - 0.5, det->c[1] - 0.5);
      o.covariance_px2 = centre_var * Eigen::Matrix2d::Identity();
      for (const auto& p : det->p) o.corners.emplace_back(p[0] - 0.5, p[1] - 0.5);
      o.score = std::clamp(det->decision_margin / 100.0, 0.0, 1.0);
      set.observations.push_back(std::move(o));
    }
    apriltag_detections_destroy(detections);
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
