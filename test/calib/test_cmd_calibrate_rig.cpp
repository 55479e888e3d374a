// mcloc calibrate-rig end to end on public real data: OpenCV's left01..14 / right01..14 pairs
// (opencv-doc, 9x6 inner corners of 25 mm) as a 2-camera rig, against mcloc calibrate-stereo on
// the same pairs; the files it writes; a camera whose frames share no instant (CSV times).
#include "../common/run_mcloc.hpp"

#include "multicam_localization/calib/rig_sources.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kPairs = {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"};

struct Folders {
  fs::path root;
  bool ok = true;
};

// left/ and right/ folders of links to the pairs (the data folder holds other images too).
Folders make_folders(const std::string& tag) {
  Folders f;
  f.root = fs::temp_directory_path() / ("mcl_rig_cli_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(f.root);
  for (const char* side : {"left", "right", "other"}) fs::create_directories(f.root / side);
  for (const auto& i : kPairs)
    for (const std::string side : {"left", "right"}) {
      const fs::path src = fs::path(MCL_OPENCV_DATA_DIR) / (side + i + ".jpg");
      if (!fs::exists(src))
        f.ok = false;
      else
        fs::create_symlink(src, f.root / side / (side + i + ".jpg"));
    }
  return f;
}

}  // namespace

TEST(CmdCalibrateRig, OpenCvPairsAgreeWithCalibrateStereo) {
  const auto f = make_folders("pairs");
  if (!f.ok) GTEST_SKIP() << "opencv-doc's left/right images are not installed";
  const auto out = f.root / "out";
  const auto rig = run_mcloc("calibrate-rig --target chessboard:9x6:0.025 --source left=" + (f.root / "left").string() +
                             " right=" + (f.root / "right").string() + " --out-dir " + out.string() + " --json");
  ASSERT_EQ(rig.exit_code, 0) << rig.out;
  const auto j = nlohmann::json::parse(rig.out);
  EXPECT_EQ(j["reference"], "left");
  EXPECT_EQ(j["views"], 13);
  ASSERT_EQ(j["cameras"].size(), 2u);
  std::string left_list, right_list;
  for (const auto& i : kPairs) {
    left_list += " " + (f.root / "left" / ("left" + i + ".jpg")).string();
    right_list += " " + (f.root / "right" / ("right" + i + ".jpg")).string();
  }
  const auto st =
      run_mcloc("calibrate-stereo --board 9x6 --square 0.025 --left" + left_list + " --right" + right_list + " --json");
  ASSERT_EQ(st.exit_code, 0) << st.out;
  const auto s = nlohmann::json::parse(st.out);
  // calibrate-stereo: p_right = R p_left + T. calibrate-rig: p_left = T_ref_camera p_right.
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = s["R"][r][c];
  const Eigen::Vector3d T(s["T"][0], s["T"][1], s["T"][2]);
  const auto& right = j["cameras"][1];
  const auto& tj = right["T_ref_cam"];
  const Eigen::Vector3d t(tj["translation"][0], tj["translation"][1], tj["translation"][2]);
  const Eigen::Quaterniond q(tj["rotation_xyzw"][3].get<double>(), tj["rotation_xyzw"][0].get<double>(),
                             tj["rotation_xyzw"][1].get<double>(), tj["rotation_xyzw"][2].get<double>());
  const Eigen::Vector3d t_stereo = -R.transpose() * T;  // right's centre in left
  const double angle_deg = Eigen::AngleAxisd(q.toRotationMatrix() * R).angle() * 180 / M_PI;
  std::printf(
      "baseline rig %.5f m, stereo %.5f m; |dt| %.3f mm; rotation difference %.4f deg; rms left %.3f right %.3f px\n",
      t.norm(), T.norm(), (t - t_stereo).norm() * 1e3, angle_deg, j["cameras"][0]["rms_px"].get<double>(),
      right["rms_px"].get<double>());
  EXPECT_NEAR(t.norm(), T.norm(), 0.5e-3);
  EXPECT_LT((t - t_stereo).norm(), 0.5e-3);
  EXPECT_LT(angle_deg, 0.05);
  EXPECT_LT(right["rms_px"].get<double>(), 0.5);
  EXPECT_GT(right["translation_sd_m"][0].get<double>(), 0.0);
  // The files: each camera_info and the extrinsics rig file the triangulator and lab.launch read.
  const auto left_info = mcl::camera::read_camera_info_file((out / "left.yaml").string());
  EXPECT_EQ(left_info.width, 640);
  EXPECT_NEAR(left_info.K(0, 0), j["cameras"][0]["camera_info"]["K"][0].get<double>(), 1e-6);
  const auto cams = mcl::geometry::read_camera_rig_file((out / "extrinsics.yaml").string());
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_EQ(cams[1].frame_id, "right_optical");
  EXPECT_LT((cams[1].view.T_map_camera.translation() - t).norm(), 1e-9);
  fs::remove_all(f.root);
}

TEST(CmdCalibrateRig, ACameraSharingNoInstantIsNamedAndTheOthersAreWritten) {
  const auto f = make_folders("unlinked");
  if (!f.ok) GTEST_SKIP() << "opencv-doc's left/right images are not installed";
  // "other" sees the right camera's images, at times no other camera has a frame.
  std::ofstream csv(f.root / "times.csv");
  csv << "camera,frame,time_s\n";
  for (size_t k = 0; k < kPairs.size(); ++k) {
    fs::create_symlink(fs::path(MCL_OPENCV_DATA_DIR) / ("right" + kPairs[k] + ".jpg"),
                       f.root / "other" / ("o" + kPairs[k] + ".jpg"));
    csv << "left," << k << "," << k << "\nright," << k << "," << k << "\nother," << k << "," << k + 0.5 << "\n";
  }
  csv.close();
  const auto out = f.root / "out";
  const auto r =
      run_mcloc("calibrate-rig --target chessboard:9x6:0.025 --source left=" + (f.root / "left").string() +
                " right=" + (f.root / "right").string() + " other=" + (f.root / "other").string() +
                " --sync times:" + (f.root / "times.csv").string() + " --out-dir " + out.string() + " --json");
  EXPECT_EQ(r.exit_code, 3) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["errors"].size(), 1u);
  EXPECT_NE(j["errors"][0].get<std::string>().find("'other'"), std::string::npos) << j["errors"][0];
  EXPECT_FALSE(j["cameras"][2]["solved"].get<bool>());
  EXPECT_TRUE(fs::exists(out / "left.yaml"));
  EXPECT_TRUE(fs::exists(out / "right.yaml"));
  EXPECT_FALSE(fs::exists(out / "other.yaml"));
  EXPECT_EQ(mcl::geometry::read_camera_rig_file((out / "extrinsics.yaml").string()).size(), 2u);
  fs::remove_all(f.root);
}

TEST(CmdCalibrateRig, BadUsageIsRefusedWithWhatToDo) {
  auto r = run_mcloc("calibrate-rig --target chessboard:9x6 --source a=/tmp b=/tmp --json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("chessboard:COLSxROWS:SQUARE_M"), std::string::npos) << r.out;
  r = run_mcloc("calibrate-rig --target chessboard:9x6:0.02 --source a=/tmp --json");
  EXPECT_EQ(r.exit_code, 2);
  r = run_mcloc("calibrate-rig --target chessboard:9x6:0.02 --source a=/nonexistent.mp4 b=/nonexistent2.mp4 --json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("does not exist"), std::string::npos) << r.out;
}

TEST(CmdCalibrateRig, RosbagTopicsBecomeStampedFoldersThatMatchByWindow) {
  // scripts/bag_to_frames.py: the rosbag source of calibrate-rig (the core reads no bag itself).
  const fs::path out = fs::temp_directory_path() / ("mcl_rig_bag_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string cmd = "/usr/bin/python3 " + std::string(MCL_SOURCE_DIR) + "/scripts/bag_to_frames.py " +
                          MCL_SOURCE_DIR + "/test/data/sim_replay.bag " + out.string() +
                          " cam1=/cam1/image_raw/compressed cam2=/cam2/image_raw/compressed > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::vector<std::vector<mcl::calib::FrameKey>> keys(2);
  for (int c = 0; c < 2; ++c) {
    auto source = mcl::calib::open_frame_source((out / ("cam" + std::to_string(c + 1))).string());
    mcl::calib::SourceFrame f;
    while (source->next(f)) {
      ASSERT_TRUE(std::isfinite(f.stamp_s));
      EXPECT_GT(f.stamp_s, 1.7e9);  // the bag's header stamps, from the nanosecond file names
      keys[c].push_back({f.index, f.stamp_s});
    }
  }
  EXPECT_EQ(keys[0].size(), 43u);  // rosbag info: 43 and 44 messages
  EXPECT_EQ(keys[1].size(), 44u);
  // The sim's cameras run free (up to one 100 ms period apart): a 60 ms window pairs most frames.
  const auto inst = mcl::calib::match_frames({"cam1", "cam2"}, keys, mcl::calib::SyncSpec::parse("window:0.06"));
  std::set<int> a(inst[0].begin(), inst[0].end());
  int paired = 0;
  for (int i : inst[1]) paired += a.count(i);
  EXPECT_GE(paired, 20);
  EXPECT_NE(std::system(("/usr/bin/python3 " + std::string(MCL_SOURCE_DIR) + "/scripts/bag_to_frames.py " +
                         MCL_SOURCE_DIR + "/test/data/sim_replay.bag " + out.string() + " x=/no/such/topic 2>/dev/null")
                            .c_str()),
            0);
  fs::remove_all(out);
}
