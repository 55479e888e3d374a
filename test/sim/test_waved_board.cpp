// The simulator's waved board: corners found in rendered frames land where the truth pose
// projects them, for ChArUco, AprilGrid and chessboard textures; the board is hidden from a camera
// that sees its back.
#include "multicam_localization/calib/rig_target.hpp"
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/sim/waved_board.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace mcl;

TEST(WavedBoard, DetectedCornersMatchTheTruthPoseInEveryTexture) {
  auto cfg = sim::LabParams::default_lab();
  const sim::Lab lab(cfg, 1);
  for (const char* spec : {"charuco:7x5:0.1:0.075:DICT_4X4_250", "aprilgrid:6x4:0.1:0.3", "chessboard:10x7:0.07"}) {
    sim::WavedBoardParams bc;
    bc.target = spec;
    const sim::WavedBoard board(lab, bc);
    const calib::TargetDetector detector(board.target());
    const auto object = board.target().object_points();
    int views = 0;
    double sq = 0;
    int n = 0;
    std::vector<double> errs;
    for (double t = 0.0; t < 16.0; t += 2.0) {
      const auto T = board.T_map_board(t);
      for (int c = 0; c < lab.num_cameras(); ++c) {
        cv::Mat img = lab.render(c, t);
        board.draw(c, t, img);
        const auto v = detector.detect(img);
        if (v.empty()) continue;
        ++views;
        for (size_t i = 0; i < v.ids.size(); ++i) {
          const auto& p = object[v.ids[i]];
          const auto uv = lab.project(c, T * Eigen::Vector3d(p.x, p.y, p.z));
          ASSERT_TRUE(uv.has_value());
          const double e = std::hypot(uv->x() - v.pixels[i].x, uv->y() - v.pixels[i].y);
          // A chessboard is found without identity: either orientation.
          double e_turned = e;
          if (board.target().ambiguous_orientation()) {
            const auto& q = object[board.target().rotated_ids()[v.ids[i]]];
            const auto uv2 = lab.project(c, T * Eigen::Vector3d(q.x, q.y, q.z));
            e_turned = std::hypot(uv2->x() - v.pixels[i].x, uv2->y() - v.pixels[i].y);
          }
          const double err = std::min(e, e_turned);
          sq += err * err;
          ++n;
          errs.push_back(err);
        }
      }
    }
    const double rms = n ? std::sqrt(sq / n) : 0;
    std::sort(errs.begin(), errs.end());
    const double p95 = errs.empty() ? 0 : errs[errs.size() * 95 / 100];
    std::printf("%s: %d views, %d corners, rms %.3f px, 95%% %.3f px, max %.3f px\n", spec, views, n, rms, p95,
                errs.empty() ? 0.0 : errs.back());
    EXPECT_GE(views, 4) << spec;
    EXPECT_LT(rms, 0.35) << spec;
    EXPECT_LT(p95, 0.6) << spec;
  }
}

TEST(WavedBoard, TheBackOfTheBoardShowsNoTarget) {
  const sim::Lab lab(sim::LabParams::default_lab(), 1);
  const sim::WavedBoard board(lab);
  const calib::TargetDetector detector(board.target());
  // Over a turn, each camera sees the printed side only while it faces that camera's side.
  int back_views = 0, back_frames = 0;
  for (double t = 0.0; t < 16.0; t += 1.0) {
    const auto T = board.T_map_board(t);
    for (int c = 0; c < lab.num_cameras(); ++c) {
      const Eigen::Vector3d to_cam = lab.T_map_camera(c).translation() - T.translation();
      // ChArUco z points into the board: the printed side faces -z.
      if (T.linear().col(2).dot(to_cam) < 0.1 * to_cam.norm()) continue;
      ++back_frames;
      cv::Mat img = lab.render(c, t);
      board.draw(c, t, img);
      back_views += !detector.detect(img).empty();
    }
  }
  EXPECT_GT(back_frames, 10);
  EXPECT_EQ(back_views, 0);
}
