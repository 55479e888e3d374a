#include "multicam_localization/calib/rig_sources.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace mcl::calib {
namespace {

namespace fs = std::filesystem;

class FolderSource : public FrameSource {
 public:
  explicit FolderSource(const std::string& dir) : dir_(dir) {
    static const std::set<std::string> exts = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
    for (const auto& e : fs::directory_iterator(dir)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if (e.is_regular_file() && exts.count(ext)) files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty())
      throw std::runtime_error("image folder '" + dir + "' holds no images (png, jpg, bmp, tif, pgm, ppm)");
  }
  bool next(SourceFrame& f) override {
    while (pos_ < files_.size()) {
      const std::string& path = files_[pos_];
      const int index = static_cast<int>(pos_++);
      cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
      if (img.empty()) {
        ++skipped_;
        continue;
      }
      // Names that are plain frame numbers (000123.jpg, as mcloc sim writes them) give the index:
      // a dropped frame then leaves a gap instead of shifting every later frame.
      const std::string stem = fs::path(path).stem().string();
      const bool frame_number =
          !stem.empty() && stem.size() < 10 && stem.find_first_not_of("0123456789") == std::string::npos;
      f.index = frame_number ? std::stoi(stem) : index;
      f.stamp_s = frame_number ? std::numeric_limits<double>::quiet_NaN() : stamp_from_file_name(path);
      f.image = img;
      return true;
    }
    return false;
  }
  std::string describe() const override {
    return "folder '" + dir_ + "' (" + std::to_string(files_.size()) + " images)";
  }

 private:
  std::string dir_;
  std::vector<std::string> files_;
  size_t pos_ = 0;
};

class VideoSource : public FrameSource {
 public:
  explicit VideoSource(const std::string& path) : path_(path) {
    if (!fs::exists(path)) throw std::runtime_error("source '" + path + "' does not exist");
    if (!cap_.open(path, cv::CAP_FFMPEG))
      throw std::runtime_error(
          "video '" + path + "' cannot be opened with OpenCV's FFmpeg backend (not a video, or a codec FFmpeg lacks)");
  }
  bool next(SourceFrame& f) override {
    // A frame FFmpeg cannot decode ends read(); grab() moves past it.
    for (int attempts = 0; attempts < 100; ++attempts) {
      if (!cap_.grab()) return false;
      const int index = index_++;
      const double stamp = cap_.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
      cv::Mat img;
      if (!cap_.retrieve(img) || img.empty()) {
        ++skipped_;
        continue;
      }
      f.index = index;
      f.stamp_s = stamp;
      f.image = img;
      return true;
    }
    return false;
  }
  std::string describe() const override { return "video '" + path_ + "'"; }

 private:
  std::string path_;
  cv::VideoCapture cap_;
  int index_ = 0;
};

}  // namespace

double stamp_from_file_name(const std::string& path) {
  const std::string stem = fs::path(path).stem().string();
  if (stem.empty()) return std::numeric_limits<double>::quiet_NaN();
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(stem, &used);
  } catch (const std::exception&) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  if (used != stem.size() || !std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
  const bool integer = stem.find_first_not_of("0123456789") == std::string::npos;
  if (integer && stem.size() < 10) return std::numeric_limits<double>::quiet_NaN();  // a frame number
  if (integer && stem.size() >= 16) return v * 1e-9;
  return v;
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& path) {
  if (fs::is_directory(path)) return std::make_unique<FolderSource>(path);
  return std::make_unique<VideoSource>(path);
}

SyncSpec SyncSpec::parse(const std::string& text) {
  SyncSpec s;
  if (text == "index") return s;
  if (text.rfind("window:", 0) == 0) {
    s.mode = Mode::kWindow;
    size_t used = 0;
    try {
      s.window_s = std::stod(text.substr(7), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() - 7 || !(s.window_s > 0))
      throw std::invalid_argument("--sync '" + text +
                                  "': window:S needs a positive number of seconds (e.g. window:0.01)");
    return s;
  }
  if (text.rfind("times:", 0) == 0 && text.size() > 6) {
    s.mode = Mode::kTimes;
    s.times_file = text.substr(6);
    return s;
  }
  throw std::invalid_argument("--sync '" + text + "': expected index, window:S or times:FILE.csv");
}

FrameTimes parse_frame_times_csv(const std::string& text, const std::string& where) {
  FrameTimes times;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    std::vector<std::string> f;
    std::string part;
    std::istringstream ls(line);
    while (std::getline(ls, part, ',')) {
      part.erase(0, part.find_first_not_of(" \t"));
      part.erase(part.find_last_not_of(" \t") + 1);
      f.push_back(part);
    }
    if (f.size() != 3)
      throw std::runtime_error(where + ": line " + std::to_string(n) + ": expected camera,frame,time_s");
    size_t a = 0, b = 0;
    int frame = 0;
    double t = 0;
    try {
      frame = std::stoi(f[1], &a);
      t = std::stod(f[2], &b);
    } catch (const std::exception&) {
      a = 0;
    }
    if (a != f[1].size() || b != f[2].size() || f[0].empty() || !std::isfinite(t)) {
      if (n == 1 && times.empty()) continue;  // a header
      throw std::runtime_error(where + ": line " + std::to_string(n) + ": '" + line + "' is not camera,frame,time_s");
    }
    if (!times[f[0]].emplace(frame, t).second)
      throw std::runtime_error(where + ": line " + std::to_string(n) + ": frame " + f[1] + " of '" + f[0] +
                               "' listed twice");
  }
  if (times.empty()) throw std::runtime_error(where + ": no frame times");
  return times;
}

std::vector<std::vector<int>> match_frames(const std::vector<std::string>& cameras,
                                           const std::vector<std::vector<FrameKey>>& frames, const SyncSpec& sync,
                                           const FrameTimes& times) {
  if (cameras.size() != frames.size()) throw std::invalid_argument("match_frames: one frame list per camera");
  std::vector<std::vector<int>> instant(frames.size());
  for (size_t c = 0; c < frames.size(); ++c) instant[c].assign(frames[c].size(), -1);
  if (sync.mode == SyncSpec::Mode::kIndex) {
    for (size_t c = 0; c < frames.size(); ++c)
      for (size_t k = 0; k < frames[c].size(); ++k) instant[c][k] = frames[c][k].index;
    return instant;
  }
  struct Entry {
    double t;
    int camera;
    int pos;
  };
  std::vector<Entry> entries;
  for (size_t c = 0; c < frames.size(); ++c) {
    const std::map<int, double>* cam_times = nullptr;
    if (sync.mode == SyncSpec::Mode::kTimes) {
      const auto it = times.find(cameras[c]);
      if (it == times.end())
        throw std::invalid_argument("frame times " + sync.times_file + ": no rows for camera '" + cameras[c] + "'");
      cam_times = &it->second;
    }
    for (size_t k = 0; k < frames[c].size(); ++k) {
      double t = frames[c][k].stamp_s;
      if (cam_times) {
        const auto it = cam_times->find(frames[c][k].index);
        if (it == cam_times->end()) continue;
        t = it->second;
      } else if (!std::isfinite(t)) {
        throw std::invalid_argument(
            "camera '" + cameras[c] + "' frame " + std::to_string(frames[c][k].index) +
            " has no stamp (name folder images by their time, or use --sync index or times:FILE.csv)");
      }
      entries.push_back({t, static_cast<int>(c), static_cast<int>(k)});
    }
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.t < b.t || (a.t == b.t && a.camera < b.camera); });
  const double window = sync.mode == SyncSpec::Mode::kWindow ? sync.window_s : 1e-3;
  std::vector<bool> used(entries.size(), false);
  int next_instant = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    if (used[i]) continue;
    std::set<int> cams;
    for (size_t j = i; j < entries.size() && entries[j].t - entries[i].t <= window; ++j) {
      if (used[j] || cams.count(entries[j].camera)) continue;
      cams.insert(entries[j].camera);
      used[j] = true;
      instant[entries[j].camera][entries[j].pos] = next_instant;
    }
    ++next_instant;
  }
  return instant;
}

}  // namespace mcl::calib
