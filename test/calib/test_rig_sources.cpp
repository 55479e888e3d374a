// Rig calibration sources and frame matching: video files written with OpenCV's FFmpeg backend
// (MJPEG .avi, MPEG-4 .mp4) and image folders read back with their frames and stamps and the board
// found in them; index, window and CSV-times matching.
#include "multicam_localization/calib/rig_sources.hpp"
#include "multicam_localization/calib/rig_target.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

using namespace mcl::calib;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("mcl_rig_sources_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Frame k: the ChArUco texture shifted by k px on a grey 640x480 canvas.
cv::Mat frame(const cv::Mat& texture, int k) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::Mat bgr;
  cv::cvtColor(texture, bgr, cv::COLOR_GRAY2BGR);
  bgr.copyTo(img(cv::Rect(60 + 4 * k, 40 + 2 * k, bgr.cols, bgr.rows)));
  return img;
}

}  // namespace

TEST(RigSources, VideoFilesAreReadFrameByFrameWithStampsAndTheBoardFound) {
  const auto spec = TargetSpec::parse("charuco:6x4:0.04:0.03:DICT_4X4_50");
  const cv::Mat texture = render_target(spec, 2000, 10);  // 500 x 340 px
  const TargetDetector detector(spec);
  const auto dir = temp_dir("video");
  for (const auto& [name, fourcc] :
       std::vector<std::pair<std::string, int>>{{"board.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G')},
                                                {"board.mp4", cv::VideoWriter::fourcc('m', 'p', '4', 'v')}}) {
    const std::string path = (dir / name).string();
    cv::VideoWriter writer(path, cv::CAP_FFMPEG, fourcc, 10.0, cv::Size(640, 480));
    ASSERT_TRUE(writer.isOpened()) << name;
    for (int k = 0; k < 12; ++k) writer.write(frame(texture, k));
    writer.release();
    auto source = open_frame_source(path);
    SourceFrame f;
    int n = 0, with_board = 0;
    while (source->next(f)) {
      EXPECT_EQ(f.index, n) << name;
      EXPECT_NEAR(f.stamp_s, n * 0.1, 0.011) << name;  // 10 fps
      EXPECT_EQ(f.image.size(), cv::Size(640, 480));
      with_board += detector.detect(f.image).ids.size() == static_cast<size_t>(spec.corner_count());
      ++n;
    }
    EXPECT_EQ(n, 12) << name;
    EXPECT_EQ(with_board, 12) << name;
  }
  EXPECT_THROW(open_frame_source((dir / "missing.mp4").string()), std::runtime_error);
  fs::remove_all(dir);
}

TEST(RigSources, ImageFoldersInNameOrderWithStampsFromTheNames) {
  const auto dir = temp_dir("folder");
  cv::Mat img(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::imwrite((dir / "1702000000.250.png").string(), img);
  cv::imwrite((dir / "1702000000.150.jpg").string(), img);
  cv::imwrite((dir / "1702000000350000000.png").string(), img);  // nanoseconds
  std::ofstream(dir / "notes.txt") << "not an image";
  auto source = open_frame_source(dir.string());
  std::vector<double> stamps;
  SourceFrame f;
  while (source->next(f)) stamps.push_back(f.stamp_s);
  ASSERT_EQ(stamps.size(), 3u);
  EXPECT_NEAR(stamps[0], 1702000000.150, 1e-6);
  EXPECT_NEAR(stamps[1], 1702000000.250, 1e-6);
  EXPECT_NEAR(stamps[2], 1702000000.350, 1e-6);
  EXPECT_TRUE(std::isnan(stamp_from_file_name("left01.jpg")));
  fs::remove_all(dir);
  const auto empty = temp_dir("empty");
  EXPECT_THROW(open_frame_source(empty.string()), std::runtime_error);
  fs::remove_all(empty);
}

TEST(RigSources, SyncSpecs) {
  EXPECT_EQ(SyncSpec::parse("index").mode, SyncSpec::Mode::kIndex);
  EXPECT_DOUBLE_EQ(SyncSpec::parse("window:0.02").window_s, 0.02);
  EXPECT_EQ(SyncSpec::parse("times:t.csv").times_file, "t.csv");
  for (const char* bad : {"window:", "window:-1", "window:1s", "times:", "stamps"})
    EXPECT_THROW(SyncSpec::parse(bad), std::invalid_argument) << bad;
}

TEST(RigSources, CsvTimesMatchFramesOfCamerasThatStartedAtDifferentTimes) {
  // cam2 started 3 frames later than cam1 and is 0.4 ms off; cam3's frame 2 is not listed.
  const auto times = parse_frame_times_csv(
      "camera,frame,time_s\n"
      "cam1,0,10.0\ncam1,1,10.1\ncam1,2,10.2\ncam1,3,10.3\n"
      "cam2,0,10.3004\ncam2,1,10.0004\ncam2,2,10.1004\n"
      "cam3,0,10.1\ncam3,1,10.2\n");
  const std::vector<std::string> cams = {"cam1", "cam2", "cam3"};
  const std::vector<std::vector<FrameKey>> frames = {
      {{0, 0}, {1, 0}, {2, 0}, {3, 0}}, {{0, 0}, {1, 0}, {2, 0}}, {{0, 0}, {1, 0}, {2, 0}}};
  const auto inst = match_frames(cams, frames, SyncSpec::parse("times:t.csv"), times);
  EXPECT_EQ(inst[0][0], inst[1][1]);  // 10.0
  EXPECT_EQ(inst[0][1], inst[1][2]);  // 10.1
  EXPECT_EQ(inst[0][1], inst[2][0]);
  EXPECT_EQ(inst[0][2], inst[2][1]);  // 10.2
  EXPECT_EQ(inst[0][3], inst[1][0]);  // 10.3
  EXPECT_EQ(inst[2][2], -1);          // not listed
  std::set<int> distinct(inst[0].begin(), inst[0].end());
  EXPECT_EQ(distinct.size(), 4u);
  // A camera the CSV does not list, and malformed rows, are named.
  try {
    match_frames({"cam1", "cam9"}, {{{0, 0}}, {{0, 0}}}, SyncSpec::parse("times:t.csv"), times);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'cam9'"), std::string::npos) << e.what();
  }
  try {
    parse_frame_times_csv("cam1,0,1.0\ncam1,x,2.0\n", "t.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("t.csv: line 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_frame_times_csv("cam1,0,1.0\ncam1,0,2.0\n"), std::runtime_error);  // listed twice
}

TEST(RigSources, WindowMatchingTakesOneFramePerCameraWithinTheWindow) {
  // Two cameras at 10 fps, cam2 2 ms late with a 3 ms jitter; a 15 ms window pairs frame k with k.
  std::vector<std::vector<FrameKey>> frames(2);
  for (int k = 0; k < 20; ++k) {
    frames[0].push_back({k, 5.0 + 0.1 * k});
    frames[1].push_back({k, 5.0 + 0.1 * k + 0.002 + 0.003 * std::sin(k)});
  }
  const auto inst = match_frames({"a", "b"}, frames, SyncSpec::parse("window:0.015"));
  for (int k = 0; k < 20; ++k) EXPECT_EQ(inst[0][k], inst[1][k]) << k;
  // A window shorter than the offset pairs nothing.
  const auto none = match_frames({"a", "b"}, frames, SyncSpec::parse("window:0.0001"));
  for (int k = 0; k < 20; ++k) EXPECT_NE(none[0][k], none[1][k]) << k;
  // Frames without stamps cannot be matched by window.
  EXPECT_THROW(match_frames({"a", "b"}, {{{0, NAN}}, {{0, 1.0}}}, SyncSpec::parse("window:0.01")),
               std::invalid_argument);
}

TEST(RigSources, FrameNumberedFolderImagesKeepTheirIndexAcrossGaps) {
  const auto dir = temp_dir("numbered");
  cv::Mat img(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* name : {"000000.jpg", "000001.jpg", "000003.jpg"})
    cv::imwrite((dir / name).string(), img);  // 2 dropped
  auto source = open_frame_source(dir.string());
  std::vector<int> idx;
  SourceFrame f;
  while (source->next(f)) {
    idx.push_back(f.index);
    EXPECT_TRUE(std::isnan(f.stamp_s));
  }
  EXPECT_EQ(idx, (std::vector<int>{0, 1, 3}));
  fs::remove_all(dir);
}
