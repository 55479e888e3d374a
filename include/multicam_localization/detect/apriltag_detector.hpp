// AprilTag detector on libapriltag (Debian's libapriltag-dev, the library apriltag_ros wraps), with
// optional per-tag pose from the tag size and a camera calibration (cv::solvePnP IPPE_SQUARE).
#pragma once

#include "multicam_localization/camera/pinhole_camera.hpp"
#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <opencv2/core.hpp>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace mcl::detect {

struct AprilTagParams {
  // tag36h11 (default), tag25h9, tag16h5, tagCircle21h7, tagCircle49h12, tagCustom48h12,
  // tagStandard41h12, tagStandard52h13, tag36h10.
  std::string family = "tag36h11";
  double decimate = 2.0;          // quad_decimate: quad search on a 1/decimate image (corners refined at full res)
  double blur_sigma = 0.0;        // quad_sigma: Gaussian blur before the quad search (negative = sharpen)
  int threads = 1;                // nthreads
  bool refine_edges = true;       // refine_edges
  double decode_sharpening = 0.25;
  int max_bits_corrected = 2;     // error bits the decoder may correct (libapriltag's default for 36h11)
  double min_decision_margin = 0; // detections with a lower decision_margin are dropped
  // Assumed corner noise (px) for the covariance of the centre: sigma^2 / 4 per axis (the centre
  // averages the information of four corners).
  double corner_sigma_px = 0.3;
};

std::vector<std::string> apriltag_families();
void validate(const AprilTagParams& params);

class AprilTagDetector {
 public:
  explicit AprilTagDetector(AprilTagParams params);  // validates; throws std::invalid_argument
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  // 8-bit grey or BGR image. Returns detector "apriltag", one Observation per tag: label = tag id,
  // class_name = family, pixel = tag centre, corners = libapriltag's 4 corners in its order
  // (counter-clockwise in the image for a tag seen from the front, starting at the tag's bottom-left
  // in its canonical orientation), score = min(1, decision_margin / 100). Sorted by id.
  // Coordinates follow OpenCV/CameraInfo (pixel centres at integers): libapriltag's raw output,
  // whose pixel centres sit at +0.5, is shifted by -0.5 px.
  // Safe to call from several threads (calls are serialized: libapriltag's detector is stateful).
  ObservationSet detect(const cv::Mat& image) const;

  const AprilTagParams& params() const { return params_; }

 private:
  AprilTagParams params_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  mutable std::mutex mutex_;
};

struct TagPose {
  int id = 0;
  // Tag frame = libapriltag's estimate_tag_pose frame (checked in test_apriltag_detector) = the
  // frame of cv::SOLVEPNP_IPPE_SQUARE: origin at the tag centre, corners 0..3 at (-s/2, s/2, 0),
  // (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0); z = x cross y.
  geometry::Transform T_camera_tag = geometry::Transform::Identity();
  double reprojection_rms_px = 0.0;
};

// Pose of each tag of `tags` (an AprilTagDetector result) from its 4 corners, for tags of side
// tag_size_m (the black square's side). Observations without 4 corners are skipped.
// Throws std::invalid_argument for tag_size_m <= 0.
std::vector<TagPose> estimate_tag_poses(const ObservationSet& tags, const camera::PinholeCamera& camera,
                                        double tag_size_m);

}  // namespace mcl::detect
