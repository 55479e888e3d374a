#include "multicam_localization/calib/rig_collector.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>

namespace mcl::calib {

RigCollector::RigCollector(TargetSpec target, std::vector<std::string> cameras, double sync_window_s)
    : detector_(std::move(target)), cameras_(std::move(cameras)), window_s_(sync_window_s) {
  if (cameras_.size() < 2) throw std::invalid_argument("rig calibration needs at least two cameras");
  if (!(window_s_ > 0)) throw std::invalid_argument("the sync window must be positive");
  keys_.resize(cameras_.size());
  views_.resize(cameras_.size());
  sizes_.resize(cameras_.size());
  cells_.assign(cameras_.size(), std::vector<bool>(16, false));
}

bool RigCollector::add_frame(int camera, double stamp_s, const cv::Mat& image) {
  if (camera < 0 || camera >= static_cast<int>(cameras_.size()))
    throw std::invalid_argument("add_frame: no such camera");
  auto view = detector_.detect(image);  // outside the lock: detection is the slow part
  std::lock_guard<std::mutex> lock(mutex_);
  if (sizes_[camera].empty()) sizes_[camera] = image.size();
  if (image.size() != sizes_[camera] || view.empty()) return false;
  for (const auto& p : view.pixels) {
    const int cx = std::clamp(static_cast<int>(4 * p.x / image.cols), 0, 3),
              cy = std::clamp(static_cast<int>(4 * p.y / image.rows), 0, 3);
    cells_[camera][cy * 4 + cx] = true;
  }
  keys_[camera].push_back({static_cast<int>(keys_[camera].size()), stamp_s});
  views_[camera].push_back(std::move(view));
  return true;
}

RigCollector::Progress RigCollector::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Progress p;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    p.views.push_back(static_cast<int>(views_[c].size()));
    p.coverage.push_back(std::count(cells_[c].begin(), cells_[c].end(), true) / 16.0);
  }
  const auto instants = match_frames(cameras_, keys_, SyncSpec{SyncSpec::Mode::kWindow, window_s_, ""});
  std::map<int, std::vector<int>> by_instant;
  for (size_t c = 0; c < instants.size(); ++c)
    for (int i : instants[c]) by_instant[i].push_back(static_cast<int>(c));
  std::map<std::pair<int, int>, int> pairs;
  for (const auto& [i, cams] : by_instant)
    for (size_t a = 0; a < cams.size(); ++a)
      for (size_t b = a + 1; b < cams.size(); ++b) pairs[{std::min(cams[a], cams[b]), std::max(cams[a], cams[b])}]++;
  for (const auto& [ab, n] : pairs) p.linked.emplace_back(cameras_[ab.first] + "-" + cameras_[ab.second], n);
  return p;
}

RigSolution RigCollector::solve(const std::vector<std::optional<camera::CameraCalibration>>& intrinsics,
                                const RigSolveOptions& options) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (intrinsics.size() != cameras_.size()) throw std::invalid_argument("solve: one intrinsics entry per camera");
  const auto instants = match_frames(cameras_, keys_, SyncSpec{SyncSpec::Mode::kWindow, window_s_, ""});
  std::vector<RigCameraInput> inputs;
  std::vector<RigView> views;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    cv::Size size = sizes_[c];
    if (size.empty() && intrinsics[c]) size = cv::Size(intrinsics[c]->width, intrinsics[c]->height);
    inputs.push_back({cameras_[c], size, intrinsics[c]});
    for (size_t k = 0; k < views_[c].size(); ++k)
      if (instants[c][k] >= 0) views.push_back({static_cast<int>(c), instants[c][k], views_[c][k]});
  }
  return solve_rig(inputs, views, detector_.spec(), options);
}

}  // namespace mcl::calib
