// Extrinsics from the simulator's renders (sim::Lab default lab: 4 cameras 1280x720 4-5 m from the
// targets, 6 orange reference discs, a 9x6 floor board, 4 tag36h11 tags), against the lab's exact
// truth. The renders go through the lab's own JPEG encoding (quality 10, as the lab streams) and
// back. The targets come from the shipped config/sim/reference_points.yaml, which the demo uses.
#include "multicam_localization/calib/bundle_adjustment.hpp"
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <memory>

using namespace mcl::calib;

namespace {

class SimExtrinsics : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = std::make_unique<mcl::sim::Lab>(mcl::sim::LabParams::default_lab(), 1);
    for (int i = 0; i < lab_->num_cameras(); ++i) {
      frames_.push_back(cv::imdecode(lab_->render_jpeg(i, 0.0), cv::IMREAD_COLOR));
    }
  }
  static void TearDownTestSuite() {
    frames_.clear();
    lab_.reset();
  }

  static ExtrinsicInputs inputs() {
    ExtrinsicInputs in;
    in.reference = read_reference_points_file(std::string(MCL_SOURCE_DIR) + "/config/sim/reference_points.yaml");
    in.blobs = default_reference_blob_params();
    in.tags = default_tag_params();
    return in;
  }

  struct Errors {
    double centre_mm, rotation_deg, centre_sd_mm;
  };
  static Errors errors(int camera, const CameraSolution& sol) {
    const auto T_truth = lab_->T_map_camera(camera);
    return {(sol.pose.camera_centre() - T_truth.translation()).norm() * 1e3,
            mcl::geometry::rotation_angle_between(sol.pose.T_map_camera().linear(), T_truth.linear()) * 180 / M_PI,
            std::sqrt(sol.pose.centre_covariance.trace()) * 1e3};
  }
  // Largest distance between a correspondence's pixel and the true projection of its map point:
  // a wrong numbering puts a pixel a corner spacing (25+ px) away.
  static double worst_pixel_error(int camera, const CameraSolution& sol) {
    double worst = 0;
    for (size_t k = 0; k < sol.points_map.size(); ++k) {
      worst = std::max(worst, (*lab_->project(camera, sol.points_map[k]) - sol.pixels[k]).norm());
    }
    return worst;
  }
  static void print(const char* method, int i, const CameraSolution& sol) {
    const auto e = errors(i, sol);
    std::printf(
        "%s %-6s: %d points + %d board corners + %d tag corners, rms %.3f px, centre error %.2f mm"
        " (predicted sd %.2f mm), rotation error %.4f deg\n",
        lab_->camera_name(i).c_str(), method, sol.reference_points_used, sol.board_corners_used, sol.tag_corners_used,
        sol.pose.rms_px, e.centre_mm, e.centre_sd_mm, e.rotation_deg);
  }

  static std::unique_ptr<mcl::sim::Lab> lab_;
  static std::vector<cv::Mat> frames_;
};
std::unique_ptr<mcl::sim::Lab> SimExtrinsics::lab_;
std::vector<cv::Mat> SimExtrinsics::frames_;

}  // namespace

TEST_F(SimExtrinsics, ShippedTargetsFileMatchesTheLab) {
  const auto in = inputs();
  ASSERT_TRUE(in.reference.has_board);
  const auto board =
      floor_board_points_map(in.reference.board, in.reference.point(1), in.reference.point(2), in.reference.point(3));
  const auto truth = lab_->board_corners();
  ASSERT_EQ(board.size(), truth.size());
  for (size_t k = 0; k < board.size(); ++k) EXPECT_LT((board[k] - truth[k]).norm(), 1e-9) << "board corner " << k;
  ASSERT_EQ(in.reference.tags.size(), lab_->tags().size());
  for (const auto& t : lab_->tags()) {
    const auto it = std::find_if(in.reference.tags.begin(), in.reference.tags.end(),
                                 [&](const TagPose& p) { return p.id == t.id; });
    ASSERT_NE(it, in.reference.tags.end()) << "tag " << t.id;
    EXPECT_DOUBLE_EQ(it->size_m, t.size_m);
    const auto corners = tag_corners_map(*it);
    for (int k = 0; k < 4; ++k)
      EXPECT_LT((corners[k] - t.corners_m[k]).norm(), 1e-9) << "tag " << t.id << " corner " << k;
  }
}

// The extrinsic calibration's target: every camera centre within 5 mm and rotation within 0.1 deg of truth.
TEST_F(SimExtrinsics, AllTargetsTogetherMeetTheFiveMillimetreTarget) {
  const auto in = inputs();
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto sol = solve_camera_from_image("all", frames_[i], lab_->calibration(i), in);
    print("all", i, sol);
    for (const auto& n : sol.notes) std::printf("  note: %s\n", n.c_str());
    const auto e = errors(i, sol);
    EXPECT_EQ(sol.board_corners_used, 54) << lab_->camera_name(i);
    EXPECT_GE(sol.tag_corners_used, 12) << lab_->camera_name(i);
    EXPECT_EQ(sol.reference_points_used, 6) << lab_->camera_name(i);
    EXPECT_LT(worst_pixel_error(i, sol), 5.0) << lab_->camera_name(i) << ": a correspondence is misnumbered";
    EXPECT_LT(sol.pose.rms_px, 1.0);
    EXPECT_LE(e.centre_mm, 5.0) << lab_->camera_name(i);
    EXPECT_LE(e.rotation_deg, 0.1) << lab_->camera_name(i);
    // The weighted covariance must be honest: the error within 3 predicted sd.
    EXPECT_LT(e.centre_mm, 3.0 * e.centre_sd_mm + 0.5) << lab_->camera_name(i);
  }
}

// The node's joint refinement (Ceres, Huber loss) on the same correspondences must not undo that:
// with every target point fixed it is each camera's robust weighted PnP.
TEST_F(SimExtrinsics, JointRefinementKeepsTheTarget) {
  const auto in = inputs();
  std::vector<CameraSolution> solutions;
  std::vector<mcl::camera::CameraCalibration> calibs;
  std::vector<std::string> names;
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    solutions.push_back(solve_camera_from_image("all", frames_[i], lab_->calibration(i), in));
    calibs.push_back(lab_->calibration(i));
    names.push_back(lab_->camera_name(i));
  }
  const auto ba = refine_solutions_jointly(solutions, calibs, names);
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto T = mcl::geometry::invert(ba.cameras[i].T_camera_map), T_truth = lab_->T_map_camera(i);
    const double centre_mm = (T.translation() - T_truth.translation()).norm() * 1e3;
    const double rot_deg = mcl::geometry::rotation_angle_between(T.linear(), T_truth.linear()) * 180 / M_PI;
    std::printf("%s joint : centre error %.2f mm, rotation error %.4f deg, rms %.3f px\n", lab_->camera_name(i).c_str(),
                centre_mm, rot_deg, ba.camera_rms_px[i]);
    EXPECT_LE(centre_mm, 5.0) << lab_->camera_name(i);
    EXPECT_LE(rot_deg, 0.1) << lab_->camera_name(i);
  }
}

// The floor board alone (numbered from reference points 1, 2, 3 seen as blobs).
TEST_F(SimExtrinsics, FloorBoardIsFoundNumberedAndSolved) {
  const auto in = inputs();
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto sol = solve_camera_from_image("board", frames_[i], lab_->calibration(i), in);
    print("board", i, sol);
    const auto e = errors(i, sol);
    ASSERT_EQ(sol.board_corners_used, 54);
    EXPECT_LT(worst_pixel_error(i, sol), 1.0) << lab_->camera_name(i) << ": the board is misnumbered";
    EXPECT_LT(sol.pose.rms_px, 0.5);
    // 54 corners spanning 0.8 m x 0.5 m at 4.5 m: a few mm (the covariance predicts 2.7-3.5 mm sd).
    EXPECT_LT(e.centre_mm, std::max(3.0, 3.0 * e.centre_sd_mm)) << lab_->camera_name(i);
    EXPECT_LT(e.rotation_deg, 0.15) << lab_->camera_name(i);
  }
}

// The tags alone (method tags: ids number the corners).
TEST_F(SimExtrinsics, TagsAloneLocateEveryCamera) {
  const auto in = inputs();
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto sol = solve_camera_from_image("tags", frames_[i], lab_->calibration(i), in);
    print("tags", i, sol);
    const auto e = errors(i, sol);
    EXPECT_GE(sol.tag_corners_used, 8) << lab_->camera_name(i);
    EXPECT_LT(worst_pixel_error(i, sol), 2.0) << lab_->camera_name(i);
    EXPECT_LT(e.centre_mm, std::max(3.0, 3.0 * e.centre_sd_mm)) << lab_->camera_name(i);
    EXPECT_LT(e.rotation_deg, 0.15) << lab_->camera_name(i);
  }
  ExtrinsicInputs no_tags = in;
  no_tags.reference.tags.clear();
  EXPECT_THROW(solve_camera_from_image("tags", frames_[0], lab_->calibration(0), no_tags), std::invalid_argument);
}

// The six reference points alone: the method the demo used first. At JPEG quality 10 their colour
// centroids are off by 0.5-3 px (4:2:0 chroma), so six of them cannot pin a camera 4-5 m away to
// 5 mm: the pose covariance predicts 7-20 mm, and the error must agree with that prediction.
TEST_F(SimExtrinsics, ReferencePointsAloneAgreeWithTheirCovariance) {
  const auto in = inputs();
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto sol = solve_camera_from_image("points", frames_[i], lab_->calibration(i), in);
    print("points", i, sol);
    const auto e = errors(i, sol);
    EXPECT_LT(sol.pose.rms_px, 1.5);
    EXPECT_LT(e.centre_mm, std::max(5.0, 3.0 * e.centre_sd_mm)) << lab_->camera_name(i);
    EXPECT_LT(e.rotation_deg, 0.5) << lab_->camera_name(i);
  }
}

// "all" degrades gracefully: a board section that does not match the floor is reported in the
// notes and left out, and the tags and points still calibrate the camera.
TEST_F(SimExtrinsics, MisplacedBoardIsANoteNotAWrongAnswer) {
  auto in = inputs();
  in.reference.board.first_corner_offset_m += Eigen::Vector2d(0.1, 0.0);  // one square off
  const auto sol = solve_camera_from_image("all", frames_[0], lab_->calibration(0), in);
  EXPECT_EQ(sol.board_corners_used, 0);
  ASSERT_EQ(sol.notes.size(), 1u);
  EXPECT_NE(sol.notes[0].find("does not match"), std::string::npos) << sol.notes[0];
  EXPECT_LT(worst_pixel_error(0, sol), 5.0);
}

// Where the points' error comes from (the figures in README's calibration section): the centroid
// of a floor disc's image (an ellipse) is not the projection of its centre, but for the sim's 4 cm
// discs at 4-5 m this bias is below 0.1 px; the blob detector finds the noise-free render's discs
// within 0.2 px; the quality-10 JPEG moves them by up to a few pixels (4:2:0 chroma).
TEST_F(SimExtrinsics, ReferenceDiscErrorIsTheJpegNotTheGeometry) {
  const double r = lab_->config().reference_point_radius_m;
  const mcl::detect::BlobDetector detector(default_reference_blob_params());
  double worst_bias = 0, worst_clean = 0, worst_jpeg = 0, ss_jpeg = 0;
  int n = 0;
  for (int i = 0; i < lab_->num_cameras(); ++i) {
    const auto clean = detector.detect(lab_->static_image(i)).observations;
    const auto jpeg = detector.detect(frames_[i]).observations;
    for (const auto& p : lab_->reference_points()) {
      const Eigen::Vector2d centre = *lab_->project(i, p.position_m);
      // Centroid of the projected disc outline (polygon of 720 projected rim points, with distortion).
      double area = 0;
      Eigen::Vector2d c(0, 0);
      std::vector<Eigen::Vector2d> rim;
      for (int k = 0; k < 720; ++k) {
        const double a = 2 * M_PI * k / 720;
        rim.push_back(*lab_->project(i, p.position_m + r * Eigen::Vector3d(std::cos(a), std::sin(a), 0)));
      }
      for (size_t k = 0; k < rim.size(); ++k) {
        const auto& u = rim[k];
        const auto& v = rim[(k + 1) % rim.size()];
        const double cross = u.x() * v.y() - v.x() * u.y();
        area += cross;
        c += (u + v) * cross;
      }
      c /= 3 * area;
      worst_bias = std::max(worst_bias, (c - centre).norm());
      const auto nearest = [&](const std::vector<mcl::detect::Observation>& obs) {
        double best = std::numeric_limits<double>::infinity();
        for (const auto& o : obs) best = std::min(best, (o.pixel - c).norm());
        return best;
      };
      worst_clean = std::max(worst_clean, nearest(clean));
      const double e = nearest(jpeg);
      worst_jpeg = std::max(worst_jpeg, e);
      ss_jpeg += e * e;
      ++n;
    }
  }
  std::printf(
      "reference discs over 4 cameras: ellipse-centroid bias <= %.3f px; blob centroid error <= %.3f px on the"
      " noise-free render, <= %.2f px (rms %.2f px) on the quality-10 JPEG\n",
      worst_bias, worst_clean, worst_jpeg, std::sqrt(ss_jpeg / n));
  EXPECT_LT(worst_bias, 0.1);
  EXPECT_LT(worst_clean, 0.25);
  EXPECT_LT(worst_jpeg, 5.0);  // still numbered: the gate of method all is 2 x max_numbering_rms_px
}
