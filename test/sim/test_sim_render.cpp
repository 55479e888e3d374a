// The renderer puts things where the truth says: measured with plain OpenCV on the rendered pixels
// (moments of colour masks, cornerSubPix) and libapriltag, against closed-form projections.
#include "multicam_localization/sim/lab.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <memory>

namespace {

using mcl::sim::Lab;
using mcl::sim::LabParams;

LabParams clean_config(bool distortion) {
  LabParams cfg = LabParams::default_lab();
  cfg.render.noise_sigma = 0.0;
  cfg.render.vignetting = 0.0;
  if (!distortion) {
    for (auto& c : cfg.cameras) c.D.assign(5, 0.0);
  }
  return cfg;
}

const Lab& undistorted_lab() {
  static const Lab lab(clean_config(false), 7);
  return lab;
}

const Lab& distorted_lab() {
  static const Lab lab(clean_config(true), 7);
  return lab;
}

// Pixel centre of the image ellipse of a conic given in normalized camera coordinates (3x3, symmetric).
Eigen::Vector2d conic_centre_px(const Eigen::Matrix3d& C_norm, const Eigen::Matrix3d& K) {
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d C = Kinv.transpose() * C_norm * Kinv;
  return -C.topLeftCorner<2, 2>().inverse() * C.topRightCorner<2, 1>();
}

// Image conic (normalized coordinates) of a circle of radius r on the floor z = 0 centred at c_map.
Eigen::Matrix3d floor_circle_conic(const Lab& lab, int cam, const Eigen::Vector3d& c_map, double r) {
  const Eigen::Isometry3d T_camera_map = lab.T_map_camera(cam).inverse();
  // Floor point (x, y) relative to the circle centre -> homogeneous normalized image point: H.
  Eigen::Matrix3d H;
  H.col(0) = T_camera_map.linear().col(0);
  H.col(1) = T_camera_map.linear().col(1);
  H.col(2) = T_camera_map * c_map;
  const Eigen::Matrix3d Q = Eigen::Vector3d(1.0, 1.0, -r * r).asDiagonal();
  const Eigen::Matrix3d Hinv = H.inverse();
  return Hinv.transpose() * Q * Hinv;
}

// Coverage-weighted centroid of a colour blob around `near`: weight(pixel) in [0, 1] estimates the
// fraction of the pixel the object covers (anti-aliased edges count partially), summed over the
// connected pixels of weight > 0 within `radius` of `near`. nullopt if nothing is there.
template <typename Weight>
std::optional<Eigen::Vector2d> weighted_centroid(const cv::Mat& bgr, const Eigen::Vector2d& near, int radius,
                                                 Weight weight, double* area = nullptr) {
  double m00 = 0, m10 = 0, m01 = 0;
  const int u0 = std::max(0, static_cast<int>(near.x()) - radius),
            u1 = std::min(bgr.cols - 1, static_cast<int>(near.x()) + radius);
  const int v0 = std::max(0, static_cast<int>(near.y()) - radius),
            v1 = std::min(bgr.rows - 1, static_cast<int>(near.y()) + radius);
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const double w = weight(bgr.at<cv::Vec3b>(v, u));
      m00 += w;
      m10 += w * u;
      m01 += w * v;
    }
  }
  if (area) *area = m00;
  if (m00 < 1.0) return std::nullopt;
  return Eigen::Vector2d(m10 / m00, m01 / m00);
}

// Orange (0, 110, 255) on the grey floor (R - B about 8): coverage from R - B.
double orange_weight(const cv::Vec3b& p) { return std::clamp((p[2] - p[0] - 8.0) / (255.0 - 8.0), 0.0, 1.0); }

// Flat-shaded green marker (40, 200, 40) on floor or wall (G - max(B, R) <= 6): coverage from G - max(B, R).
double green_weight(const cv::Vec3b& p) {
  return std::clamp((p[1] - std::max(p[0], p[2]) - 3.0) / (160.0 - 3.0), 0.0, 1.0);
}

TEST(SimLayout, EveryReferencePointAndBoardCornerIsSeenByEveryCamera) {
  const Lab& lab = distorted_lab();
  ASSERT_EQ(lab.num_cameras(), 4);
  ASSERT_EQ(lab.reference_points().size(), 6u);
  ASSERT_EQ(lab.board_corners().size(), 54u);
  for (int c = 0; c < lab.num_cameras(); ++c) {
    const auto& cal = lab.calibration(c);
    EXPECT_EQ(cal.width, 1280);
    EXPECT_EQ(cal.height, 720);
    EXPECT_NEAR(cal.K(0, 0), 1255.0, 15.0);
    EXPECT_TRUE(cal.validate().empty()) << cal.validate();
    const Eigen::Vector3d centre = lab.T_map_camera(c).translation();
    EXPECT_NEAR(centre.z(), 2.0, 0.15) << "camera " << c << " should be mounted about 2 m high";
    std::vector<Eigen::Vector3d> pts = lab.board_corners();
    for (const auto& r : lab.reference_points()) pts.push_back(r.position_m);
    for (const auto& p : pts) {
      const auto uv = lab.project(c, p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_TRUE(lab.calibration(c).pinhole().in_image(*uv, 20.0))
          << "camera " << c << " point " << p.transpose() << " at " << uv->transpose();
      // Not hidden by an obstacle: the static depth there is the point's own depth.
      const Eigen::Vector3d p_camera = lab.T_map_camera(c).inverse() * p;
      const float depth =
          lab.static_depth(c).at<float>(static_cast<int>(std::lround(uv->y())), static_cast<int>(std::lround(uv->x())));
      EXPECT_NEAR(depth, p_camera.z(), 0.05 * p_camera.z());
    }
  }
}

TEST(SimLayout, MarkerSeenByAtLeastTwoCamerasAlongTheWholeLoop) {
  const Lab& lab = distorted_lab();
  const double period = lab.robot().loop_period_s();
  EXPECT_NEAR(period, 60.0, 5.0);
  for (double t = 0.0; t < period; t += 0.25) {
    int seen = 0;
    for (int c = 0; c < lab.num_cameras(); ++c) seen += lab.marker_visible(c, t, 30.0) ? 1 : 0;
    EXPECT_GE(seen, 2) << "t=" << t;
  }
}

// A lab with more cameras (any number of cameras, from one list): the first four are the default lab's, the
// others hang in the middles of the walls and see what the calibration and the localizer need.
TEST(SimLayout, MoreCamerasKeepTheFirstFourAndSeeTheTargetsAndTheMarker) {
  const LabParams four = LabParams::default_lab();
  const LabParams eight = LabParams::default_lab(LabParams::kMaxDefaultCameras);
  ASSERT_EQ(four.cameras.size(), 4u);
  ASSERT_EQ(eight.cameras.size(), 8u);
  for (size_t c = 0; c < 4; ++c) {
    EXPECT_EQ(eight.cameras[c].name, four.cameras[c].name);
    EXPECT_EQ(eight.cameras[c].position_m, four.cameras[c].position_m);
    EXPECT_EQ(eight.cameras[c].look_at_m, four.cameras[c].look_at_m);
    EXPECT_EQ(eight.cameras[c].fx, four.cameras[c].fx);
  }
  EXPECT_THROW(LabParams::default_lab(0), std::invalid_argument);
  EXPECT_THROW(LabParams::default_lab(LabParams::kMaxDefaultCameras + 1), std::invalid_argument);
  LabParams cfg = eight;
  cfg.render.noise_sigma = 0.0;
  const Lab lab(cfg, 7);
  const Eigen::Vector2d centre = cfg.floor_centre();
  for (int c = 4; c < lab.num_cameras(); ++c) {
    EXPECT_EQ(lab.camera_name(c), "cam" + std::to_string(c + 1));
    const Eigen::Vector3d position = lab.T_map_camera(c).translation();
    // On a wall (0.15 m in), half-way along it.
    const Eigen::Vector2d from_centre = position.head<2>() - centre;
    EXPECT_NEAR(std::max(std::abs(from_centre.x()), std::abs(from_centre.y())), 2.85, 1e-9) << c;
    EXPECT_NEAR(std::min(std::abs(from_centre.x()), std::abs(from_centre.y())), 0.0, 1e-9) << c;
    int points_seen = 0;
    for (const auto& r : lab.reference_points()) {
      const auto uv = lab.project(c, r.position_m);
      points_seen += uv && lab.calibration(c).pinhole().in_image(*uv, 20.0) ? 1 : 0;
    }
    EXPECT_EQ(points_seen, 6) << "camera " << c << ": the start-up calibration needs the reference points";
    const double period = lab.robot().loop_period_s();
    int marker_seen = 0, samples = 0;
    for (double t = 0.0; t < period; t += 0.25, ++samples) marker_seen += lab.marker_visible(c, t, 30.0) ? 1 : 0;
    EXPECT_GE(marker_seen, 0.9 * samples) << "camera " << c << " should see the marker most of the loop";
  }
}

TEST(SimRender, ReferencePointCentresLandWhereTheTruthProjectsThem) {
  const Lab& lab = undistorted_lab();
  const double r = lab.config().reference_point_radius_m;
  double worst = 0.0;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    const cv::Mat img = lab.render(c, 0.0);
    for (const auto& p : lab.reference_points()) {
      const Eigen::Vector2d expected =
          conic_centre_px(floor_circle_conic(lab, c, p.position_m, r), lab.calibration(c).K);
      // The projected centre of the disc differs from the ellipse centre (perspective), but little.
      EXPECT_LT((expected - *lab.project(c, p.position_m)).norm(), 0.5);
      const auto got = weighted_centroid(img, expected, 20, orange_weight);
      ASSERT_TRUE(got.has_value()) << "camera " << c << " point " << p.id;
      worst = std::max(worst, (*got - expected).norm());
      EXPECT_LT((*got - expected).norm(), 0.1) << "camera " << c << " point " << p.id;
    }
  }
  RecordProperty("worst_px", std::to_string(worst));
}

TEST(SimRender, ReferencePointsWithLensDistortionLandWhereTheDistortedTruthIs) {
  const Lab& lab = distorted_lab();
  const double r = lab.config().reference_point_radius_m;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    const cv::Mat img = lab.render(c, 0.0);
    const auto cam = lab.calibration(c).pinhole();
    for (const auto& p : lab.reference_points()) {
      // Ellipse centre in normalized coordinates, then through the lens.
      const Eigen::Vector2d centre_norm =
          conic_centre_px(floor_circle_conic(lab, c, p.position_m, r), Eigen::Matrix3d::Identity());
      const auto expected = cam.project(Eigen::Vector3d(centre_norm.x(), centre_norm.y(), 1.0));
      ASSERT_TRUE(expected.has_value());
      const auto got = weighted_centroid(img, *expected, 20, orange_weight);
      ASSERT_TRUE(got.has_value()) << "camera " << c << " point " << p.id;
      EXPECT_LT((*got - *expected).norm(), 0.1) << "camera " << c << " point " << p.id;
    }
  }
}

TEST(SimRender, BoardCornersLandWhereTheTruthProjectsThem) {
  for (const Lab* lab : {&undistorted_lab(), &distorted_lab()}) {
    for (int c = 0; c < lab->num_cameras(); ++c) {
      cv::Mat gray;
      cv::cvtColor(lab->render(c, 0.0), gray, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> corners, truth;
      for (const auto& p : lab->board_corners()) {
        const auto uv = *lab->project(c, p);
        truth.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
        corners.emplace_back(static_cast<float>(uv.x() + 0.8), static_cast<float>(uv.y() - 0.6));  // a perturbed start
      }
      cv::cornerSubPix(gray, corners, cv::Size(3, 3), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
      double sum2 = 0.0, worst = 0.0;
      for (size_t i = 0; i < corners.size(); ++i) {
        const double e = std::hypot(corners[i].x - truth[i].x, corners[i].y - truth[i].y);
        sum2 += e * e;
        worst = std::max(worst, e);
      }
      const double rms = std::sqrt(sum2 / corners.size());
      EXPECT_LT(rms, 0.1) << "camera " << c;
      EXPECT_LT(worst, 0.3) << "camera " << c;
    }
  }
}

TEST(SimRender, MarkerSphereIsItsTrueProjectedConic) {
  LabParams cfg = clean_config(false);
  cfg.render.ambient = 1.0;  // flat shading: the pixel colour then measures coverage
  cfg.render.diffuse = 0.0;
  cfg.render.supersampling = 1;
  const Lab lab(cfg, 7);
  const double rs = lab.config().robot.marker_radius_m();
  int checked = 0;
  for (double t : {0.0, 11.0, 23.5, 37.0, 50.0}) {
    for (int c = 0; c < lab.num_cameras(); ++c) {
      if (!lab.marker_visible(c, t, 40.0)) continue;
      const Eigen::Vector3d s = lab.T_map_camera(c).inverse() * lab.marker_position(t);
      // Silhouette cone of the sphere: x^T (s s^T - (|s|^2 - r^2) I) x = 0.
      const Eigen::Matrix3d C = s * s.transpose() - (s.squaredNorm() - rs * rs) * Eigen::Matrix3d::Identity();
      const Eigen::Vector2d expected = conic_centre_px(C, lab.calibration(c).K);
      const cv::Mat img = lab.render(c, t);
      double mask_area = 0.0;
      const auto got = weighted_centroid(img, expected, 90, green_weight, &mask_area);
      ASSERT_TRUE(got.has_value()) << "camera " << c << " t " << t;
      EXPECT_LT((*got - expected).norm(), 0.05) << "camera " << c << " t " << t;
      // Its area matches the ellipse's (pi a b).
      const Eigen::Matrix3d Kinv = lab.calibration(c).K.inverse();
      const Eigen::Matrix3d Cp = Kinv.transpose() * C * Kinv;
      const Eigen::Matrix2d A = Cp.topLeftCorner<2, 2>();
      const double k = Cp(2, 2) - Cp.topRightCorner<2, 1>().dot(A.inverse() * Cp.topRightCorner<2, 1>());
      const double area = M_PI * std::abs(k) / std::sqrt(A.determinant());
      EXPECT_NEAR(mask_area, area, 0.01 * area) << "camera " << c << " t " << t;
      ++checked;
    }
  }
  EXPECT_GE(checked, 10);
}

TEST(SimRender, TagCornersMatchLibapriltagDetections) {
  const Lab& lab = undistorted_lab();
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0;
  int matched = 0;
  double sum_err = 0.0;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    cv::Mat gray;
    cv::cvtColor(lab.render(c, 0.0), gray, cv::COLOR_BGR2GRAY);
    image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step), gray.data};
    zarray_t* detections = apriltag_detector_detect(detector, &im);
    for (int i = 0; i < zarray_size(detections); ++i) {
      apriltag_detection_t* det;
      zarray_get(detections, i, &det);
      const mcl::sim::TagTruth* truth = nullptr;
      for (const auto& t : lab.tags()) {
        if (t.id == det->id) truth = &t;
      }
      ASSERT_NE(truth, nullptr) << "detected a tag id the lab does not have: " << det->id;
      for (int k = 0; k < 4; ++k) {
        const auto uv = *lab.project(c, truth->corners_m[static_cast<size_t>(k)]);
        const double e = std::hypot(det->p[k][0] - uv.x(), det->p[k][1] - uv.y());
        sum_err += e;
        // libapriltag's own corner error on these steep views is up to ~1.5 px; a wrong order is tens.
        EXPECT_LT(e, 2.0) << "camera " << c << " tag " << det->id << " corner " << k;
      }
      ++matched;
    }
    apriltag_detections_destroy(detections);
  }
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  EXPECT_GE(matched, 8) << "most of the 16 tag views should be detected";
  EXPECT_LT(sum_err / (4.0 * std::max(matched, 1)), 0.8);
}

TEST(SimRender, SameSeedGivesByteIdenticalJpegsAndAnotherSeedDoesNot) {
  LabParams cfg = LabParams::default_lab();
  cfg.cameras.resize(1);  // keep the test quick
  cfg.render.supersampling = 1;
  cfg.render.exposure_s = 0.05;  // exercise motion blur as well
  const Lab a(cfg, 42), b(cfg, 42), other(cfg, 43);
  for (double t : {0.0, 1.3, 17.1}) {
    const auto ja = a.render_jpeg(0, t);
    EXPECT_EQ(ja, b.render_jpeg(0, t)) << "t=" << t;
    EXPECT_NE(ja, other.render_jpeg(0, t)) << "t=" << t;
    EXPECT_EQ(ja.size() > 1000, true);
    EXPECT_EQ(ja[0], 0xFF);
    EXPECT_EQ(ja[1], 0xD8);
  }
  // Successive frames differ (the robot moves, the noise changes).
  EXPECT_NE(a.render_jpeg(0, 0.0), a.render_jpeg(0, 0.1));
}

TEST(SimConfig, BadConfigIsRejectedWithTheReason) {
  LabParams cfg = LabParams::default_lab();
  cfg.cameras[1].position_m.z() = 5.0;
  try {
    Lab lab(cfg, 1);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam2"), std::string::npos) << e.what();
  }
  cfg = LabParams::default_lab();
  cfg.render.jpeg_quality = 0;
  EXPECT_THROW(Lab(cfg, 1), std::invalid_argument);
  cfg = LabParams::default_lab();
  cfg.robot.path.clear();
  EXPECT_THROW(Lab(cfg, 1), std::invalid_argument);
  EXPECT_THROW(undistorted_lab().render(4, 0.0), std::out_of_range);
}

}  // namespace

// The one-camera stretch: inside it every camera but the kept one renders the room without the
// robot (and the truth says it does not see the marker); outside it, and for the kept camera,
// nothing changes.
TEST(SimRender, OneCameraStretchBlindsEveryOtherCamera) {
  LabParams cfg = clean_config(false);
  cfg.render.supersampling = 1;
  const Lab normal(cfg, 7);
  cfg.one_camera_stretch = {"cam2", 10.0, 16.0};
  const Lab blinded(cfg, 7);
  int checked = 0;
  for (double t : {9.9, 10.0, 13.0, 15.9, 16.0}) {
    const bool inside = t >= 10.0 && t < 16.0;
    for (int c = 0; c < blinded.num_cameras(); ++c) {
      const bool kept = blinded.camera_name(c) == "cam2";
      if (!normal.marker_visible(c, t)) continue;
      ++checked;
      EXPECT_EQ(blinded.marker_visible(c, t), kept || !inside) << "camera " << c << " t " << t;
      const cv::Mat a = normal.render(c, t), b = blinded.render(c, t);
      const double diff = cv::norm(a, b, cv::NORM_L1);
      if (kept || !inside) {
        EXPECT_EQ(diff, 0.0) << "camera " << c << " t " << t;
      } else {
        // No robot: the image is the static scene.
        EXPECT_EQ(cv::norm(b, blinded.static_image(c), cv::NORM_L1), 0.0) << "camera " << c << " t " << t;
        EXPECT_GT(diff, 0.0);
      }
    }
  }
  EXPECT_GE(checked, 12);
  cfg.one_camera_stretch = {"cam9", 10.0, 16.0};
  EXPECT_NE(cfg.validate().find("cam9"), std::string::npos);
  cfg.one_camera_stretch = {"cam2", 16.0, 10.0};
  EXPECT_NE(cfg.validate().find("start_s < end_s"), std::string::npos);
}
