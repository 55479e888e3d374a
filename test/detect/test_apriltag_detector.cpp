// AprilTagDetector on ViSP's real AprilTag photos (with their published corner and pose ground
// truth) and on tags rendered here through a known camera pose.
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "render.hpp"
#include "small_tags.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>
}

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <map>

using mcl::detect::AprilTagDetector;
using mcl::detect::AprilTagParams;
namespace render = mcl::detect::test;

namespace {

const std::string kVisp = std::string(MCL_VISP_DATA_DIR) + "/ViSP-images/AprilTag";

double corner_rms(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double s = 0;
  for (size_t k = 0; k < 4; ++k) s += (a[k] - b[k]).squaredNorm();
  return std::sqrt(s / 4);
}

// Renders tag `id` of tag36h11 (black square side tag_size_m) at pose T_camera_tag through K, the
// tag plane's bitmap cell (c, r) covering X in [(c - 5) s / 8, (c - 4) s / 8), Y likewise (bitmap
// 10 x 10 cells with the white border; the black square is cells 1..8).
cv::Mat render_tag(int id, const Eigen::Matrix3d& K, const Eigen::Isometry3d& T_camera_tag, double tag_size_m,
                   cv::Size size) {
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* bitmap = apriltag_to_image(family, id);
  cv::Mat img(size, CV_8UC3, cv::Scalar(160, 160, 160));
  Eigen::Matrix3d H;
  H.col(0) = T_camera_tag.linear().col(0);
  H.col(1) = T_camera_tag.linear().col(1);
  H.col(2) = T_camera_tag.translation();
  const Eigen::Matrix3d Hinv = (K * H).inverse();
  const double cell = tag_size_m / 8;
  const int n = bitmap->width;
  auto shade = [&](double x, double y, bool want_white) {
    const Eigen::Vector3d p = Hinv * Eigen::Vector3d(x, y, 1);
    const double X = p.x() / p.z(), Y = p.y() / p.z();
    const int c = static_cast<int>(std::floor(X / cell + n / 2.0)),
              r = static_cast<int>(std::floor(Y / cell + n / 2.0));
    if (c < 0 || r < 0 || c >= n || r >= n) return false;
    const bool white = bitmap->buf[r * bitmap->stride + c] > 127;
    return white == want_white;
  };
  // Two passes of coverage painting: black cells, then white cells.
  render::paint(
      img, [&](double x, double y) { return shade(x, y, false); }, cv::Vec3b(15, 15, 15), 0, 0, size.width, size.height,
      4);
  render::paint(
      img, [&](double x, double y) { return shade(x, y, true); }, cv::Vec3b(240, 240, 240), 0, 0, size.width,
      size.height, 4);
  free(bitmap->buf);  // image_u8_destroy is not exported by Debian's libapriltag
  free(bitmap);
  tag36h11_destroy(family);
  return img;
}

Eigen::Vector2d project(const Eigen::Matrix3d& K, const Eigen::Isometry3d& T, double X, double Y) {
  const Eigen::Vector3d p = K * (T * Eigen::Vector3d(X, Y, 0));
  return p.hnormalized();
}

}  // namespace

TEST(AprilTagDetector, RealPhotoMatchesVispGroundTruthCornersAndPoses) {
  const cv::Mat img = cv::imread(kVisp + "/AprilTag.pgm", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << "ViSP images not found in " << kVisp;
  // Ground truth: "36h11_id:_N" then 4 corners as (row, column) = (v, u), produced by ViSP with
  // libapriltag's convention (pixel centres at +0.5): shifted here to ours.
  std::map<int, std::vector<Eigen::Vector2d>> truth;
  {
    std::ifstream f(kVisp + "/ground_truth_detection.txt");
    std::string tag;
    while (f >> tag) {
      const int id = std::stoi(tag.substr(tag.rfind('_') + 1));
      for (int k = 0; k < 4; ++k) {
        double v, u;
        f >> v >> u;
        truth[id].emplace_back(u - 0.5, v - 0.5);
      }
    }
  }
  ASSERT_EQ(truth.size(), 12u);
  AprilTagParams p;
  p.decimate = 1.0;  // as ViSP's regression test
  const auto set = AprilTagDetector(p).detect(img);
  ASSERT_EQ(set.observations.size(), truth.size());
  double worst = 0;
  for (const auto& o : set.observations) {
    ASSERT_TRUE(truth.count(o.label)) << "unexpected id " << o.label;
    ASSERT_EQ(o.corners.size(), 4u);
    const double rms = corner_rms(o.corners, truth[o.label]);  // same order: libapriltag's
    worst = std::max(worst, rms);
    EXPECT_EQ(o.class_name, "tag36h11");
  }
  std::printf("ViSP AprilTag.pgm: worst corner rms vs ground truth %.3f px over %zu tags\n", worst,
              set.observations.size());
  EXPECT_LT(worst, 0.5);

  // Poses: ViSP's reference (tx ty tz, theta-u) for tag size 0.053 m and its camera
  // (fx 615.1674805, fy 615.1675415, cx 312.1889954, cy 243.4373779, no distortion), with ViSP's
  // pixel convention (libapriltag's): its principal point is -0.5 px in ours.
  Eigen::Matrix3d K;
  K << 615.1674805, 0, 312.1889954 - 0.5, 0, 615.1675415, 243.4373779 - 0.5, 0, 0, 1;
  const mcl::camera::PinholeCamera camera(K, {}, 640, 480);
  const auto poses = mcl::detect::estimate_tag_poses(set, camera, 0.053);
  ASSERT_EQ(poses.size(), truth.size());
  std::map<int, Eigen::Isometry3d> ref;
  {
    std::ifstream f(kVisp + "/ground_truth_pose.txt");
    std::string tag;
    while (f >> tag) {
      Eigen::Vector3d t, tu;
      f >> t.x() >> t.y() >> t.z() >> tu.x() >> tu.y() >> tu.z();
      ref[std::stoi(tag.substr(tag.rfind('_') + 1))] =
          mcl::geometry::make_transform(mcl::geometry::rotation_from_rodrigues(tu), t);
    }
  }
  double worst_t = 0, worst_normal_deg = 0;
  for (const auto& pose : poses) {
    const auto& R = ref.at(pose.id);
    worst_t = std::max(worst_t, (pose.T_camera_tag.translation() - R.translation()).norm());
    // The tag normal, whatever in-plane axes ViSP's frame uses (it flips z with respect to
    // libapriltag's frame).
    const double c = std::abs(pose.T_camera_tag.linear().col(2).dot(R.linear().col(2)));
    worst_normal_deg = std::max(worst_normal_deg, std::acos(std::min(1.0, c)) * 180 / M_PI);
    EXPECT_LT(pose.reprojection_rms_px, 1.0);
  }
  std::printf("ViSP poses: worst translation error %.4f m, worst normal error %.2f deg\n", worst_t, worst_normal_deg);
  EXPECT_LT(worst_t, 0.005);  // ViSP's own tolerance
  EXPECT_LT(worst_normal_deg, 5.0);
}

TEST(AprilTagDetector, VispBenchmarkFamiliesMatchPublishedCorners) {
  const std::vector<std::pair<std::string, std::string>> families = {{"tag36h11", "tag36_11"},
                                                                     {"tag25h9", "tag25_09"},
                                                                     {"tag16h5", "tag16_05"},
                                                                     {"tagCircle21h7", "tag21_07"},
                                                                     {"tagStandard41h12", "tag41_12"}};
  for (const auto& [family, stem] : families) {
    const cv::Mat img = cv::imread(kVisp + "/benchmark/640x480/" + stem + "_640x480.png", cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << stem;
    std::map<int, std::vector<Eigen::Vector2d>> truth;  // id then 4 corners as (x, y), libapriltag's convention
    std::ifstream f(kVisp + "/benchmark/640x480/corners_" + stem + ".txt");
    int id;
    while (f >> id) {
      for (int k = 0; k < 4; ++k) {
        double x, y;
        f >> x >> y;
        truth[id].emplace_back(x - 0.5, y - 0.5);
      }
    }
    AprilTagParams p;
    p.family = family;
    p.decimate = 1.0;
    p.min_decision_margin = 30;  // tag16h5 decodes noise otherwise
    const auto set = AprilTagDetector(p).detect(img);
    int matched = 0;
    for (const auto& o : set.observations) {
      ASSERT_TRUE(truth.count(o.label)) << family << ": false detection id " << o.label;
      EXPECT_LT(corner_rms(o.corners, truth[o.label]), 0.5) << family << " id " << o.label;
      ++matched;
    }
    EXPECT_EQ(matched, static_cast<int>(truth.size())) << family;
  }
}

TEST(AprilTagDetector, RenderedTagCornersCentreAndPose) {
  Eigen::Matrix3d K;
  K << 1255, 0, 640.5, 0, 1250, 359.5, 0, 0, 1;
  const double size_m = 0.16;
  AprilTagParams p;  // defaults: decimate 2
  const AprilTagDetector detector(p);
  int k = 0;
  for (const Eigen::Vector3d& rvec :
       {Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(-0.5, 0.3, 2.5), Eigen::Vector3d(0.7, -0.2, -1.0)}) {
    const int id = 3 + 11 * k++;
    const auto T =
        mcl::geometry::make_transform(mcl::geometry::rotation_from_rodrigues(rvec), Eigen::Vector3d(0.05, -0.03, 1.2));
    const cv::Mat img = render_tag(id, K, T, size_m, cv::Size(1280, 720));
    const auto set = detector.detect(img);
    ASSERT_EQ(set.observations.size(), 1u) << "id " << id;
    const auto& o = set.observations[0];
    EXPECT_EQ(o.label, id);
    // Truth: the four outer corners of the black square and the projected centre.
    std::vector<Eigen::Vector2d> truth;
    for (auto [X, Y] : std::vector<std::pair<double, double>>{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
      truth.push_back(project(K, T, X * size_m / 2, Y * size_m / 2));
    for (const auto& c : o.corners) {
      double best = 1e9;
      for (const auto& t : truth) best = std::min(best, (c - t).norm());
      EXPECT_LT(best, 0.3) << "id " << id;
    }
    EXPECT_LT((o.pixel - project(K, T, 0, 0)).norm(), 0.3);
    // Pose: translation and normal against the truth, and against libapriltag's own estimator.
    const auto poses = mcl::detect::estimate_tag_poses(set, mcl::camera::PinholeCamera(K, {}, 1280, 720), size_m);
    ASSERT_EQ(poses.size(), 1u);
    EXPECT_LT((poses[0].T_camera_tag.translation() - T.translation()).norm(), 0.005);
    EXPECT_GT(std::abs(poses[0].T_camera_tag.linear().col(2).dot(T.linear().col(2))), std::cos(2 * M_PI / 180));

    // libapriltag's own pipeline on the same image: its detection and its pose estimator
    // (homography + orthogonal iteration), independent of our IPPE_SQUARE path.
    apriltag_family_t* family = tag36h11_create();
    apriltag_detector_t* td = apriltag_detector_create();
    apriltag_detector_add_family_bits(td, family, 2);
    td->quad_decimate = 2.0f;
    cv::Mat grey;
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
    image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step[0]), grey.data};
    zarray_t* dets = apriltag_detector_detect(td, &im);
    ASSERT_EQ(zarray_size(dets), 1);
    apriltag_detection_t* det = nullptr;
    zarray_get(dets, 0, &det);
    // Same corners, in our convention (libapriltag's pixel centres are at +0.5).
    for (int c = 0; c < 4; ++c)
      EXPECT_LT((o.corners[c] - Eigen::Vector2d(det->p[c][0] - 0.5, det->p[c][1] - 0.5)).norm(), 1e-9);
    apriltag_detection_info_t info{det, size_m, K(0, 0), K(1, 1), K(0, 2) + 0.5, K(1, 2) + 0.5};
    apriltag_pose_t lib_pose;
    estimate_tag_pose(&info, &lib_pose);
    Eigen::Matrix3d R_lib;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_lib(r, c) = MATD_EL(lib_pose.R, r, c);
    const Eigen::Vector3d t_lib(MATD_EL(lib_pose.t, 0, 0), MATD_EL(lib_pose.t, 1, 0), MATD_EL(lib_pose.t, 2, 0));
    EXPECT_LT((poses[0].T_camera_tag.translation() - t_lib).norm(), 0.003);
    EXPECT_LT(mcl::geometry::rotation_angle_between(poses[0].T_camera_tag.linear(), R_lib), 2 * M_PI / 180)
        << "our frame must be libapriltag's";
    free(lib_pose.R);  // matd_destroy is not exported by Debian's libapriltag; it is free()
    free(lib_pose.t);
    apriltag_detections_destroy(dets);
    apriltag_detector_destroy(td);
    tag36h11_destroy(family);
  }
}

TEST(AprilTagDetector, NoTagsNoFalsePositivesAndBadParameters) {
  const AprilTagDetector detector{AprilTagParams{}};
  for (const char* name : {"aloeL.jpg", "fruits.jpg", "left01.jpg"}) {
    const cv::Mat img = cv::imread(std::string(MCL_OPENCV_DATA_DIR) + "/" + name);
    if (img.empty()) continue;
    EXPECT_TRUE(detector.detect(img).observations.empty()) << name;
  }
  AprilTagParams p;
  p.family = "tag99h99";
  EXPECT_THROW(AprilTagDetector{p}, std::invalid_argument);
  p = AprilTagParams{};
  p.decimate = 0.5;
  EXPECT_THROW(AprilTagDetector{p}, std::invalid_argument);
  EXPECT_THROW(detector.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(mcl::detect::estimate_tag_poses({}, mcl::camera::PinholeCamera(), 0.0), std::invalid_argument);
}

namespace {

// Tags of `truth` found with the right id, centre within 1 px; worst corner error of those.
struct Recall {
  int found = 0;
  double worst_corner_px = 0;
};
Recall recall(const mcl::detect::ObservationSet& set, const std::vector<render::RenderedTag>& truth) {
  Recall r;
  for (const auto& t : truth)
    for (const auto& o : set.observations) {
      if (o.label != t.id || (o.pixel - t.centre).norm() > 1.0) continue;
      ++r.found;
      for (const auto& c : o.corners) {
        double best = 1e9;
        for (const auto& tc : t.corners) best = std::min(best, (c - tc).norm());
        r.worst_corner_px = std::max(r.worst_corner_px, best);
      }
      break;
    }
  return r;
}

}  // namespace

TEST(AprilTagDetector, SmallTagPassKeepsDecimateOneRecallOnRenderedSmallTags) {
  for (auto [lo, hi] : {std::pair{12.0, 20.0}, {18.0, 30.0}}) {
    const auto scene = render::render_small_tags(lo, hi, 7);
    AprilTagParams plain;
    plain.small_tag_pass = false;  // decimate 2 alone
    AprilTagParams full = plain;
    full.decimate = 1.0;
    const AprilTagDetector two_pass{AprilTagParams{}};
    const auto r_plain = recall(AprilTagDetector(plain).detect(scene.grey), scene.tags);
    const auto r_full = recall(AprilTagDetector(full).detect(scene.grey), scene.tags);
    const auto set = two_pass.detect(scene.grey);
    const auto r_two = recall(set, scene.tags);
    const auto stats = two_pass.last_pass_stats();
    std::printf(
        "tags %.0f-%.0f px: decimate 2 %d, decimate 1 %d, two-pass %d of %zu (%zu regions, %.2f of the image)\n", lo,
        hi, r_plain.found, r_full.found, r_two.found, scene.tags.size(), stats.regions, stats.region_area_fraction);
    EXPECT_GE(r_two.found, r_full.found) << lo << "-" << hi << " px";
    EXPECT_GE(r_two.found, static_cast<int>(scene.tags.size()) - 1);
    EXPECT_EQ(set.observations.size(), static_cast<size_t>(r_two.found)) << "no duplicate or false tag";
    // Corners as good as decimate 1's (libapriltag's accuracy on a 12 px tag is ~1.5 px).
    std::printf("  worst corner error: decimate 1 %.2f px, two-pass %.2f px\n", r_full.worst_corner_px,
                r_two.worst_corner_px);
    EXPECT_LE(r_two.worst_corner_px, r_full.worst_corner_px + 0.1);
    EXPECT_LT(r_two.worst_corner_px, 0.15 * lo);
    EXPECT_EQ(stats.added_tags, static_cast<size_t>(r_two.found - r_plain.found));
  }
}

TEST(AprilTagDetector, SmallTagPassOnVispPhotoScaledDown) {
  const cv::Mat img = cv::imread(kVisp + "/AprilTag.pgm", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << "ViSP images not found in " << kVisp;
  std::map<int, std::vector<Eigen::Vector2d>> truth;  // ours: pixel centres at integers
  {
    std::ifstream f(kVisp + "/ground_truth_detection.txt");
    std::string tag;
    while (f >> tag) {
      const int id = std::stoi(tag.substr(tag.rfind('_') + 1));
      for (int k = 0; k < 4; ++k) {
        double v, u;
        f >> v >> u;
        truth[id].emplace_back(u - 0.5, v - 0.5);
      }
    }
  }
  for (double scale : {0.5, 0.4}) {
    cv::Mat small;
    cv::resize(img, small, cv::Size(), scale, scale, cv::INTER_AREA);
    AprilTagParams plain;
    plain.small_tag_pass = false;
    AprilTagParams full = plain;
    full.decimate = 1.0;
    const auto n_plain = AprilTagDetector(plain).detect(small).observations.size();
    const auto set_full = AprilTagDetector(full).detect(small);
    const auto set = AprilTagDetector(AprilTagParams{}).detect(small);
    // Scaled truth: a pixel centre x maps to (x + 0.5) scale - 0.5.
    auto worst_rms = [&](const mcl::detect::ObservationSet& found) {
      double worst = 0;
      for (const auto& o : found.observations) {
        EXPECT_TRUE(truth.count(o.label)) << "false tag id " << o.label;
        if (!truth.count(o.label)) continue;
        std::vector<Eigen::Vector2d> t;
        for (const auto& c : truth[o.label]) t.push_back((c.array() + 0.5) * scale - 0.5);
        worst = std::max(worst, corner_rms(o.corners, t));
      }
      return worst;
    };
    const double worst = worst_rms(set), worst_full = worst_rms(set_full);
    const size_t n_full = set_full.observations.size();
    std::printf(
        "AprilTag.pgm x %.1f: decimate 2 %zu, decimate 1 %zu, two-pass %zu of %zu; worst corner rms "
        "decimate 1 %.2f px, two-pass %.2f px\n",
        scale, n_plain, n_full, set.observations.size(), truth.size(), worst_full, worst);
    EXPECT_GE(set.observations.size(), n_full);
    EXPECT_EQ(set.observations.size(), truth.size());
    EXPECT_LE(worst, worst_full + 0.1);
  }
}

TEST(AprilTagDetector, SmallTagRegionsNoneOnBlankAndSkipFoundTags) {
  const cv::Mat blank(720, 1280, CV_8U, cv::Scalar(128));
  EXPECT_TRUE(mcl::detect::small_tag_regions(blank, 2, 8, 32).empty());
  const auto scene = render::render_small_tags(14, 18, 3, 3, 2);
  const auto regions = mcl::detect::small_tag_regions(scene.grey, 2, 8, 32);
  // Every tag lies inside one region, and the regions do not overlap.
  for (const auto& t : scene.tags)
    EXPECT_TRUE(std::any_of(regions.begin(), regions.end(),
                            [&](const cv::Rect& r) {
                              return std::all_of(t.corners.begin(), t.corners.end(), [&](const Eigen::Vector2d& c) {
                                return r.contains(cv::Point(int(c.x()), int(c.y())));
                              });
                            }))
        << "tag " << t.id;
  for (size_t a = 0; a < regions.size(); ++a)
    for (size_t b = a + 1; b < regions.size(); ++b) EXPECT_EQ((regions[a] & regions[b]).area(), 0);
  // Skipping the box of tag 0 drops its region.
  const auto& c0 = scene.tags[0].centre;
  const auto fewer =
      mcl::detect::small_tag_regions(scene.grey, 2, 8, 32, {cv::Rect(int(c0.x()) - 5, int(c0.y()) - 5, 10, 10)});
  EXPECT_EQ(std::count_if(fewer.begin(), fewer.end(),
                          [&](const cv::Rect& r) { return r.contains(cv::Point(int(c0.x()), int(c0.y()))); }),
            0);
  AprilTagParams p;
  p.small_tag_max_area_fraction = 1.5;
  EXPECT_THROW(AprilTagDetector{p}, std::invalid_argument);
}
