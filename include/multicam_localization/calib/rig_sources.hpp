// Where a rig calibration's frames come from, and how frames of different cameras are matched to
// the same board instant. ROS-free: video files (OpenCV's FFmpeg backend) and image folders here;
// rosbag topics and live image topics are read by the ROS glue, which hands frames over the same way.
#pragma once

#include <opencv2/core.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace mcl::calib {

struct SourceFrame {
  int index = 0;         // 0-based position in the source (a folder's frame-numbered names: that number)
  double stamp_s = 0.0;  // video: its presentation time; folder: the file name's number; NaN if none
  cv::Mat image;         // BGR
};

class FrameSource {
 public:
  /// Virtual: a source is deleted through its FrameSource pointer (open_frame_source).
  virtual ~FrameSource() = default;
  // False at the end. A frame that cannot be decoded is skipped (and counted).
  virtual bool next(SourceFrame& frame) = 0;
  virtual std::string describe() const = 0;
  int skipped() const { return skipped_; }

 protected:
  int skipped_ = 0;
};

// A directory: its .png/.jpg/.jpeg/.bmp/.tif/.tiff/.pgm/.ppm files in name order. A file named
// like "1702000000.250.jpg" or "1702000000250000000.png" gives its stamp (seconds, or nanoseconds
// when the integer has 16 digits or more); one named by a plain number of up to 9 digits
// ("000123.jpg", as mcloc sim writes) gives its frame index (and no stamp); otherwise the index
// is the position in name order. Anything else: a video file (mp4, mkv, avi, MJPEG ...) through
// OpenCV's FFmpeg backend. Throws std::runtime_error naming the path when it cannot be opened.
std::unique_ptr<FrameSource> open_frame_source(const std::string& path);

// The stamp a folder image's name gives (see above); NaN when the name is not a number.
double stamp_from_file_name(const std::string& path);

// How frames of different cameras become board instants:
//   index          frame k of every camera is instant k;
//   window:S       frames whose stamps lie within S seconds of the group's first are one instant
//                  (at most one frame per camera, the nearest);
//   times:FILE.csv the CSV gives each frame's time (rows "camera,frame,time_s", a header line is
//                  allowed); frames within 1 ms are one instant, frames not listed are not used.
struct SyncSpec {
  enum class Mode { kIndex, kWindow, kTimes } mode = Mode::kIndex;
  double window_s = 0.0;
  std::string times_file;
  static SyncSpec parse(const std::string& text);  // throws std::invalid_argument
};

// camera name -> frame index -> time (s). Throws std::runtime_error "<where>: line N: <why>".
using FrameTimes = std::map<std::string, std::map<int, double>>;
/// Parses the times CSV: rows "camera,frame,time_s", one header line allowed, blank and # lines skipped;
/// `where` names the source in errors. Also throws when there is no row or a frame is listed twice.
FrameTimes parse_frame_times_csv(const std::string& text, const std::string& where = "frame times");

// One camera's frames by (index, stamp). Returns, per camera and frame, its instant (-1: unmatched).
// For times mode, `times` must hold the CSV (a camera absent from it is an error naming it).
struct FrameKey {
  int index = 0;
  double stamp_s = 0.0;
};
/// Each camera's instant per frame under `sync`. Throws std::invalid_argument when cameras and frames
/// differ in size, a camera has no rows in `times`, or (window mode) a frame has no stamp.
std::vector<std::vector<int>> match_frames(const std::vector<std::string>& cameras,
                                           const std::vector<std::vector<FrameKey>>& frames, const SyncSpec& sync,
                                           const FrameTimes& times = {});

}  // namespace mcl::calib
