// Rig calibration time: 4 simulated cameras x FRAMES frames of 1280x720 (JPEG quality 10) of a
// waved board, detection included, through calib::TargetDetector + calib::solve_rig, beside the
// plain OpenCV chain on the same decoded frames: per frame detectMarkers + interpolateCornersCharuco
// (or findChessboardCorners + cornerSubPix for a chessboard), calibrateCamera per camera,
// stereoCalibrate of every camera against the first on their common corners. The rig path detects
// one camera per core, the plain chain runs serially as such scripts do; CPU and wall times are
// printed. A chessboard is slow to reject in these frames: the lab's floor board passes
// findChessboardCorners' fast check in every one.
//   bench_rig_calibration [FRAMES [SPEC]]   (default 100, the sim's default ChArUco)
#include "bench_common.hpp"

#include "multicam_localization/calib/rig_solver.hpp"
#include "multicam_localization/calib/rig_target.hpp"
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/sim/waved_board.hpp"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <thread>

using namespace mcl;

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 100;
  const std::string spec_text = argc > 2 ? argv[2] : sim::WavedBoardParams{}.target;
  auto cfg = sim::LabParams::default_lab();
  cfg.render.jpeg_quality = 10;
  const sim::Lab lab(cfg, 1);
  sim::WavedBoardParams bc;
  bc.target = spec_text;
  const sim::WavedBoard board(lab, bc);
  const int n = lab.num_cameras();
  // The frames as a camera delivers them: JPEG q10, decoded (not timed).
  std::vector<std::vector<cv::Mat>> images(n);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < n; ++c) {
      const double t = f / 10.0;
      cv::Mat img = lab.render(c, t);
      board.draw(c, t, img);
      images[c].push_back(cv::imdecode(lab.encode_jpeg(img), cv::IMREAD_COLOR));
    }
  std::printf("rig calibration: %d cameras x %d frames of %dx%d, JPEG q%d, %s\n", n, frames, images[0][0].cols,
              images[0][0].rows, cfg.render.jpeg_quality, spec_text.c_str());
  const auto target = calib::TargetSpec::parse(spec_text);

  // ---- calib::solve_rig (detection one camera per core, as mcloc calibrate-rig does)
  double wall0 = bench::steady_s(), cpu0 = bench::cpu_s();
  const calib::TargetDetector detector(target);
  std::vector<std::vector<calib::RigView>> per_cam(n);
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  const unsigned workers = std::max(1u, std::min(std::thread::hardware_concurrency(), static_cast<unsigned>(n)));
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (int c = next++; c < n; c = next++)
        for (int f = 0; f < frames; ++f) {
          auto v = detector.detect(images[c][f]);
          if (!v.empty()) per_cam[c].push_back({c, f, std::move(v)});
        }
    });
  for (auto& t : pool) t.join();
  const double rig_detect_wall = bench::steady_s() - wall0;
  std::vector<calib::RigView> views;
  for (auto& pc : per_cam) views.insert(views.end(), pc.begin(), pc.end());
  std::vector<calib::RigCameraInput> inputs;
  for (int c = 0; c < n; ++c) inputs.push_back({lab.camera_name(c), images[c][0].size(), std::nullopt});
  const auto sol = calib::solve_rig(inputs, views, target);
  const double rig_wall = bench::steady_s() - wall0, rig_cpu = bench::cpu_s() - cpu0;

  // ---- plain OpenCV chain, serial
  wall0 = bench::steady_s(), cpu0 = bench::cpu_s();
  const cv::Size pattern(target.cols, target.rows);
  const auto all_obj = target.object_points();
  // corners[c][f]: id -> pixel (empty: not found)
  std::vector<std::vector<std::map<int, cv::Point2f>>> corners(n, std::vector<std::map<int, cv::Point2f>>(frames));
  cv::Ptr<cv::aruco::Dictionary> dict;
  cv::Ptr<cv::aruco::CharucoBoard> charuco;
  if (target.kind == calib::TargetKind::charuco) {
    dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_250);
    if (target.dictionary != "DICT_4X4_250") std::printf("  (plain chain: only DICT_4X4_250 wired here)\n");
    charuco = cv::aruco::CharucoBoard::create(target.cols, target.rows, static_cast<float>(target.square_m),
                                              static_cast<float>(target.marker_m), dict);
  }
  for (int c = 0; c < n; ++c)
    for (int f = 0; f < frames; ++f) {
      cv::Mat grey;
      cv::cvtColor(images[c][f], grey, cv::COLOR_BGR2GRAY);
      if (charuco) {
        std::vector<std::vector<cv::Point2f>> mc;
        std::vector<int> mi, ids;
        std::vector<cv::Point2f> pts;
        cv::aruco::detectMarkers(grey, dict, mc, mi);
        if (mi.empty()) continue;
        cv::aruco::interpolateCornersCharuco(mc, mi, grey, charuco, pts, ids);
        if (ids.size() >= 8)
          for (size_t k = 0; k < ids.size(); ++k) corners[c][f][ids[k]] = pts[k];
        continue;
      }
      std::vector<cv::Point2f> pts;
      if (cv::findChessboardCorners(
              grey, pattern, pts,
              cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
        cv::cornerSubPix(grey, pts, cv::Size(5, 5), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
        for (size_t k = 0; k < pts.size(); ++k) corners[c][f][static_cast<int>(k)] = pts[k];
      }
    }
  const double plain_detect_wall = bench::steady_s() - wall0;
  std::vector<cv::Mat> K(n), D(n);
  std::vector<double> mono_rms(n, 0);
  for (int c = 0; c < n; ++c) {
    std::vector<std::vector<cv::Point3f>> o;
    std::vector<std::vector<cv::Point2f>> p;
    for (int f = 0; f < frames; ++f) {
      if (corners[c][f].empty()) continue;
      o.emplace_back(), p.emplace_back();
      for (const auto& [id, px] : corners[c][f]) o.back().push_back(all_obj[id]), p.back().push_back(px);
    }
    std::vector<cv::Mat> rv, tv;
    if (o.size() >= 4)
      mono_rms[c] = cv::calibrateCamera(o, p, images[c][0].size(), K[c], D[c], rv, tv, cv::CALIB_FIX_K3);
  }
  std::vector<double> stereo_rms(n, 0);
  std::vector<int> stereo_pairs(n, 0);
  for (int c = 1; c < n; ++c) {
    std::vector<std::vector<cv::Point3f>> o;
    std::vector<std::vector<cv::Point2f>> a, b;
    for (int f = 0; f < frames; ++f) {
      std::vector<cv::Point3f> oo;
      std::vector<cv::Point2f> aa, bb;
      for (const auto& [id, px] : corners[0][f])
        if (const auto it = corners[c][f].find(id); it != corners[c][f].end())
          oo.push_back(all_obj[id]), aa.push_back(px), bb.push_back(it->second);
      if (oo.size() >= 8) o.push_back(oo), a.push_back(aa), b.push_back(bb);
    }
    stereo_pairs[c] = static_cast<int>(o.size());
    if (o.size() < 3 || K[0].empty() || K[c].empty()) continue;  // the plain chain links every camera to the first only
    cv::Mat R, T, E, F;
    stereo_rms[c] =
        cv::stereoCalibrate(o, a, b, K[0], D[0], K[c], D[c], images[0][0].size(), R, T, E, F, cv::CALIB_FIX_INTRINSIC);
  }
  const double plain_wall = bench::steady_s() - wall0, plain_cpu = bench::cpu_s() - cpu0;

  std::printf("  solve_rig:  %.2f s wall (%.2f s detection), %.2f s CPU; rms %.3f px, %d instants", rig_wall,
              rig_detect_wall, rig_cpu, sol.rms_px, sol.instants);
  for (const auto& c : sol.cameras)
    std::printf("; %s %s %d views", c.name.c_str(), c.solved ? "solved" : "UNSOLVED", c.views);
  std::printf("\n  plain OpenCV chain: %.2f s wall (%.2f s detection), %.2f s CPU;", plain_wall, plain_detect_wall,
              plain_cpu);
  for (int c = 1; c < n; ++c)
    std::printf(" cam1-%s %d pairs rms %.3f%s;", lab.camera_name(c).c_str(), stereo_pairs[c], stereo_rms[c],
                stereo_pairs[c] < 3 ? " (not linked)" : "");
  std::printf("\n  ratio solve_rig / plain: %.2f wall, %.2f CPU\n", rig_wall / plain_wall, rig_cpu / plain_cpu);
  return 0;
}
