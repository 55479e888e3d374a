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
  double decimate = 2.0;     // quad_decimate: quad search on a 1/decimate image (corners refined at full res)
  double blur_sigma = 0.0;   // quad_sigma: Gaussian blur before the quad search (negative = sharpen)
  int threads = 1;           // nthreads
  bool refine_edges = true;  // refine_edges
  double decode_sharpening = 0.25;
  int max_bits_corrected = 2;      // error bits the decoder may correct (libapriltag's default for 36h11)
  double min_decision_margin = 0;  // detections with a lower decision_margin are dropped
  // Assumed corner noise (px) for the covariance of the centre: sigma^2 / 4 per axis (the centre
  // averages the information of four corners).
  double corner_sigma_px = 0.3;
  // Small tags: with decimate > 1, tags whose black square is under ~16 x decimate px (more when
  // tilted) are often missed by the decimated quad search. The second pass finds dark, square-ish
  // blobs of small_tag_min_px..small_tag_max_px (0: 24 x decimate) on the decimated image and runs
  // the detector at full resolution on those regions only, except around tags the first pass found
  // whose side is over 12 x decimate px. Where the regions would cover more than
  // small_tag_max_area_fraction of the image, one full-resolution pass over the whole image
  // replaces both.
  bool small_tag_pass = true;
  double small_tag_min_px = 8.0;
  double small_tag_max_px = 0.0;
  double small_tag_max_area_fraction = 0.5;
};

/// The family names AprilTagParams::family accepts, in the order listed there.
std::vector<std::string> apriltag_families();

// The second pass's regions (full-resolution pixel boxes, merged where they overlap) for an 8-bit
// grey image: dark blobs whose side on the image lies in [min_side_px, max_side_px], found on the
// image decimated by `decimate`, each grown by half its side plus 4 px. Blobs overlapping `skip`
// (boxes of tags already found) are left out: those whose centre lies in one.
std::vector<cv::Rect> small_tag_regions(const cv::Mat& grey, double decimate, double min_side_px, double max_side_px,
                                        const std::vector<cv::Rect>& skip = {});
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
  // With small_tag_pass (see AprilTagParams) tags found only by the full-resolution second pass are
  // added; a tag found by both passes is reported once, with the second pass's corners.
  // Safe to call from several threads (calls are serialized: libapriltag's detector is stateful).
  ObservationSet detect(const cv::Mat& image) const;

  /// The parameters the detector was built with.
  const AprilTagParams& params() const { return params_; }

  // What the last detect() did: regions of the second pass, their pixel share of the image,
  // whether it fell back to a whole-image full-resolution pass, tags added by the second pass and
  // first-pass tags it replaced with full-resolution corners.
  struct PassStats {
    size_t regions = 0;
    double region_area_fraction = 0;
    bool full_image_fallback = false;
    size_t added_tags = 0;
    size_t refined_tags = 0;
  };
  /// What the last detect() did (see PassStats); thread-safe.
  PassStats last_pass_stats() const;

 private:
  // One libapriltag pass over roi of grey at the detector's current decimation; detections in
  // full-image coordinates, appended to out. The caller holds mutex_.
  void run_pass(const cv::Mat& grey, const cv::Rect& roi, std::vector<Observation>& out) const;
  // The decimated pass plus full-resolution passes around candidate small tags (small_tag_pass),
  // or one full-resolution pass where those regions would cover most of the image. Sets stats_;
  // the caller holds mutex_.
  void detect_with_small_tag_pass(const cv::Mat& grey, std::vector<Observation>& observations) const;
  AprilTagParams params_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  mutable std::mutex mutex_;
  mutable PassStats stats_;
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
