// Intrinsic calibration benchmark on opencv-doc's left01..14 (13 images, 9x6 inner corners, 25 mm):
// ours (mcl::calib: detect + calibrateCamera, CALIB_FIX_ASPECT_RATIO as the reference) against
// OpenCV's shipped result (left_intrinsics.yml) and against ROS camera_calibration's
// tarfile_calibration.py run on the same images in the same run; plus the time to reject a
// 1280x720 frame without a board, against a full-resolution cv::findChessboardCorners.
#include "multicam_localization/calib/intrinsic.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {

const std::string kData = "/usr/share/doc/opencv-doc/examples/data";

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Run {
  double seconds = 0, rms = 0, fx = 0;
  std::vector<std::vector<cv::Point2f>> views;
};

Run ours(const std::vector<std::string>& paths, const mcl::calib::CornerRefinement& refinement) {
  const mcl::calib::BoardSpec board{9, 6, 0.025};
  Run r;
  const auto t0 = Clock::now();
  cv::Size size;
  for (const auto& p : paths) {
    const cv::Mat img = cv::imread(p, cv::IMREAD_GRAYSCALE);
    size = img.size();
    if (auto c = mcl::calib::find_board_corners(img, board, true, refinement)) r.views.push_back(*c);
  }
  mcl::calib::IntrinsicOptions opt;
  opt.fix_aspect_ratio = true;
  opt.outlier_factor = 0;
  const auto res = mcl::calib::calibrate_intrinsics(r.views, size, board, opt);
  r.seconds = seconds_since(t0);
  r.rms = res.rms_px;
  r.fx = res.calibration.K(0, 0);
  return r;
}

// RMS of a given K, D on our corners, with each view's pose fitted (the peer prints no RMS).
double rms_with(const cv::Mat& K, const cv::Mat& D, const std::vector<std::vector<cv::Point2f>>& views) {
  const auto obj = mcl::calib::board_object_points({9, 6, 0.025});
  double sq = 0;
  size_t n = 0;
  for (const auto& v : views) {
    cv::Mat rvec, tvec;
    cv::solvePnP(obj, v, K, D, rvec, tvec);
    cv::solvePnPRefineLM(obj, v, K, D, rvec, tvec);
    std::vector<cv::Point2f> proj;
    cv::projectPoints(obj, rvec, tvec, K, D, proj);
    for (size_t i = 0; i < proj.size(); ++i) {
      const cv::Point2f d = proj[i] - v[i];
      sq += d.dot(d);
      ++n;
    }
  }
  return std::sqrt(sq / n);
}

}  // namespace

int main() {
  std::vector<std::string> paths;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/left%02d.jpg", i);
    if (fs::exists(kData + name)) paths.push_back(kData + name);
  }
  cv::FileStorage ref(kData + "/left_intrinsics.yml", cv::FileStorage::READ);
  if (paths.empty() || !ref.isOpened()) {
    std::printf("opencv-doc images not installed (apt install opencv-doc)\n");
    return 1;
  }
  cv::Mat K_ref;
  double rms_ref = 0;
  ref["camera_matrix"] >> K_ref;
  ref["avg_reprojection_error"] >> rms_ref;
  const double fx_ref = K_ref.at<double>(0, 0);

  ours(paths, {});                          // warm-up (page cache, OpenCV's lazy init)
  const Run same = ours(paths, {11, 0.1});  // the reference's corner refinement
  const Run def = ours(paths, {});          // our default refinement window

  // Peer: ROS camera_calibration on the same images (PNG in a tarball, as it requires).
  const fs::path dir = fs::temp_directory_path() / ("mcl_bench_calib_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::string names;
  for (const auto& p : paths) {
    const std::string png = fs::path(p).stem().string() + ".png";
    cv::imwrite((dir / png).string(), cv::imread(p, cv::IMREAD_GRAYSCALE));
    names += " " + png;
  }
  const std::string tarball = (dir / "left.tar.gz").string();
  std::system(("cd " + dir.string() + " && tar czf left.tar.gz" + names).c_str());
  const std::string out_file = (dir / "ros.txt").string();
  const auto t0 = Clock::now();
  const int status =
      std::system(("PATH=/usr/bin:/bin /usr/bin/python3 /usr/lib/camera_calibration/tarfile_calibration.py " + tarball +
                   " --mono -s 9x6 -q 0.025 --fix-aspect-ratio -k 3 > " + out_file + " 2>&1")
                      .c_str());
  const double ros_s = seconds_since(t0);
  double ros_fx = 0, ros_rms = 0;
  {
    std::ifstream in(out_file);
    std::string line;
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D = cv::Mat::zeros(5, 1, CV_64F);
    bool k = false, d = false;
    while (std::getline(in, line)) {
      if (line == "camera matrix") {
        for (int r = 0; r < 3; ++r) {
          std::getline(in, line);
          std::stringstream ss(line);
          ss >> K.at<double>(r, 0) >> K.at<double>(r, 1) >> K.at<double>(r, 2);
        }
        k = true;
      } else if (line == "distortion") {
        std::getline(in, line);
        std::stringstream ss(line);
        for (int i = 0; i < 5; ++i) ss >> D.at<double>(i);
        d = true;
      }
    }
    if (status == 0 && k && d) {
      ros_fx = K.at<double>(0, 0);
      ros_rms = rms_with(K, D, def.views);
    }
  }
  fs::remove_all(dir);

  // Rejection of a 1280x720 frame without a board (a photo scaled up), ours vs full-res OpenCV.
  cv::Mat photo = cv::imread(kData + "/building.jpg", cv::IMREAD_GRAYSCALE), frame;
  cv::resize(photo, frame, cv::Size(1280, 720));
  const mcl::calib::BoardSpec board{9, 6, 0.025};
  const int reps = 20;
  auto t1 = Clock::now();
  int found = 0;
  for (int i = 0; i < reps; ++i) found += mcl::calib::find_board_corners(frame, board).has_value();
  const double reject_ms = seconds_since(t1) * 1e3 / reps;
  t1 = Clock::now();
  std::vector<cv::Point2f> corners;
  for (int i = 0; i < 3; ++i)
    found +=
        cv::findChessboardCorners(frame, {9, 6}, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  const double naive_ms = seconds_since(t1) * 1e3 / 3;

  std::printf("intrinsic calibration, opencv-doc left01..14 (%zu images, 9x6, 25 mm, CALIB_FIX_ASPECT_RATIO)\n",
              paths.size());
  std::printf("%-44s %9s %9s %10s %9s\n", "", "time_s", "rms_px", "fx_px", "fx_vs_ref");
  std::printf("%-44s %9s %9.4f %10.3f %9s\n", "OpenCV reference (left_intrinsics.yml)", "-", rms_ref, fx_ref, "-");
  std::printf("%-44s %9.3f %9.4f %10.3f %+8.3f%%\n", "ours, reference refinement (11 px, eps 0.1)", same.seconds,
              same.rms, same.fx, 100 * (same.fx / fx_ref - 1));
  std::printf("%-44s %9.3f %9.4f %10.3f %+8.3f%%\n", "ours, default refinement", def.seconds, def.rms, def.fx,
              100 * (def.fx / fx_ref - 1));
  if (ros_fx > 0) {
    std::printf("%-44s %9.3f %9.4f %10.3f %+8.3f%%\n", "ROS tarfile_calibration.py (rms on our corners)", ros_s,
                ros_rms, ros_fx, 100 * (ros_fx / fx_ref - 1));
    std::printf("time ratio ROS / ours (default): %.1fx\n", ros_s / def.seconds);
  } else {
    std::printf(
        "ROS tarfile_calibration.py failed (status %d): install ros-camera-calibration python3-image-geometry\n",
        status);
  }
  std::printf(
      "ours vs reference: rms %+.2f%% (target within 2%%), fx %+.3f%% (target within 0.5%%), total %.3f s (target <= "
      "1.5 s)\n",
      100 * (same.rms / rms_ref - 1), 100 * (same.fx / fx_ref - 1), same.seconds);
  std::printf(
      "no-board frame 1280x720: ours %.1f ms (target <= 50 ms), full-res findChessboardCorners %.1f ms, ratio "
      "%.1fx%s\n",
      reject_ms, naive_ms, naive_ms / reject_ms, found ? " (a board was found?!)" : "");
  return 0;
}
