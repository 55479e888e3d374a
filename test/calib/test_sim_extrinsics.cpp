// Extrinsics from the simulator's renders (sim::Lab default lab: 4 cameras 1280x720, 6 orange
// reference points, a 9x6 floor board), with the lab's exact truth. The renders go through the
// lab's own JPEG encoding (quality 10, as the lab streams) and back.
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

using namespace mcl::calib;

namespace {

ExtrinsicInputs inputs_for(const mcl::sim::Lab& lab) {
  ExtrinsicInputs in;
  for (const auto& p : lab.reference_points()) {
    in.reference.ids.push_back(p.id);
    in.reference.points_map.push_back(p.position_m);
  }
  in.blobs = default_reference_blob_params();
  return in;
}

cv::Mat streamed_frame(const mcl::sim::Lab& lab, int camera) {
  const auto jpeg = lab.render_jpeg(camera, 0.0);
  return cv::imdecode(jpeg, cv::IMREAD_COLOR);
}

}  // namespace

TEST(SimExtrinsics, ReferencePointsRecoverEveryCamera) {
  mcl::sim::Lab lab(mcl::sim::LabConfig::default_lab(), 1);
  const auto in = inputs_for(lab);
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const auto sol = solve_camera_from_image("points", streamed_frame(lab, i), lab.calibration(i), in);
    const auto T_truth = lab.T_map_camera(i);
    const double centre_mm = (sol.pose.camera_centre() - T_truth.translation()).norm() * 1e3;
    const double rot_deg =
        mcl::geometry::rotation_angle_between(sol.pose.T_map_cam().linear(), T_truth.linear()) * 180 / M_PI;
    std::printf("%s points: %d blobs, rms %.3f px, centre error %.2f mm (predicted sd %.2f mm), rotation error %.4f deg\n",
                lab.camera_name(i).c_str(), sol.blobs_detected, sol.pose.rms_px, centre_mm,
                std::sqrt(sol.pose.centre_covariance.trace()) * 1e3, rot_deg);
    // Six discs at JPEG quality 10 (centroid noise ~0.5 px) cannot pin a camera 4-5 m away to 5 mm:
    // the pose covariance predicts 8-20 mm. The error must agree with that prediction.
    EXPECT_LT(sol.pose.rms_px, 1.5);
    EXPECT_LT(centre_mm, std::max(5.0, 3.0 * std::sqrt(sol.pose.centre_covariance.trace()) * 1e3)) << lab.camera_name(i);
    EXPECT_LT(rot_deg, 0.5) << lab.camera_name(i);
  }
}
