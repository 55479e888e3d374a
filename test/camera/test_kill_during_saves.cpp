// kill -9 at random moments while a process saves, in a bounded loop, for every saving path of the
// core: camera_info (intrinsic calibration, set_camera_info), the extrinsics / camera rig file
// (extrinsic_calibrator, mcloc evaluate) and the localizer's time offsets. After every kill the
// file and its .bak (the previous version) must be whole documents: never partial, never empty,
// never missing.
#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/io/atomic_file.hpp"
#include "multicam_localization/motion/camera_observation.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <functional>
#include <random>
#include <sstream>

namespace {

std::string fresh_dir(const std::string& name) {
  const std::string dir = std::string(::testing::TempDir()) + "/mcl_kill_" + name + "_" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0700);
  return dir;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

mcl::camera::CameraCalibration calibration(int version) {
  mcl::camera::CameraCalibration c;
  c.camera_name = "cam1";
  c.width = 1280;
  c.height = 720;
  c.K << 1000 + version, 0, 640, 0, 1000 + version, 360, 0, 0, 1;
  c.D = {-0.1, 0.05, 0, 0, 0.001 * (version % 7)};
  c.set_monocular_projection();
  return c;
}

// Kills a child that saves `path` in a loop (version 0, 1, 2, ...) `kills` times at random moments,
// checking after each kill that `parse` accepts the file (and its .bak once there is one).
void kill_while_saving(const std::string& path, const std::function<void(int)>& save,
                       const std::function<void(const std::string&)>& parse, int kills) {
  std::mt19937 rng(18);
  save(-2);  // two versions before any kill: the file and its .bak exist from the start
  save(-1);
  int bak_seen = 0;
  for (int k = 0; k < kills; ++k) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (int v = k * 100000;; ++v) save(v);
    }
    usleep(std::uniform_int_distribution<int>(200, 20000)(rng));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0) << "kill " << k << ": the file is gone";
    ASSERT_GT(st.st_size, 0) << "kill " << k << ": an empty file";
    EXPECT_NO_THROW(parse(slurp(path))) << "kill " << k << ": a partial file";
    if (::stat((path + ".bak").c_str(), &st) == 0) {
      ++bak_seen;
      ASSERT_GT(st.st_size, 0) << "kill " << k << ": an empty .bak";
      EXPECT_NO_THROW(parse(slurp(path + ".bak"))) << "kill " << k << ": a partial .bak";
    }
  }
  EXPECT_EQ(bak_seen, kills) << "the .bak went missing";
}

constexpr int kKills = 50;

}  // namespace

TEST(KillDuringSaves, CameraInfo) {
  const std::string path = fresh_dir("info") + "/cam1.yaml";
  kill_while_saving(
      path, [&](int v) { mcl::camera::write_camera_info_file(path, calibration(v)); },
      [](const std::string& text) { mcl::camera::parse_camera_info_yaml(text); }, kKills);
}

TEST(KillDuringSaves, ExtrinsicsAndCameraRig) {
  const std::string dir = fresh_dir("rig");
  const std::string path = dir + "/extrinsics.yaml";
  auto rig_of = [](int v) {
    std::vector<mcl::geometry::RigCamera> rig(4);
    for (size_t i = 0; i < rig.size(); ++i) {
      rig[i].calibration = calibration(v + static_cast<int>(i));
      rig[i].view.name = "cam" + std::to_string(i + 1);
      rig[i].frame_id = rig[i].view.name + "_optical";
      rig[i].view.camera = rig[i].calibration.pinhole();
      rig[i].view.T_map_camera.translation() = Eigen::Vector3d(0.001 * v, static_cast<double>(i), 2.5);
    }
    return rig;
  };
  const auto parse = [&](const std::string& text) {
    const auto rig = mcl::geometry::parse_camera_rig_yaml(text, dir);
    if (rig.size() != 4) throw std::runtime_error("not 4 cameras");
  };
  kill_while_saving(
      path,
      [&](int v) {
        mcl::calib::write_extrinsics_file(path, rig_of(v), {{"cam1", 0.3, 12, "all"}});
      },
      parse, kKills);
  const std::string rig_path = dir + "/cams.yaml";
  kill_while_saving(
      rig_path, [&](int v) { mcl::geometry::write_camera_rig_file(rig_path, rig_of(v)); }, parse, kKills);
}

TEST(KillDuringSaves, TimeOffsets) {
  const std::string path = fresh_dir("offsets") + "/time_offsets.yaml";
  kill_while_saving(
      path,
      [&](int v) {
        std::map<std::string, mcl::motion::SavedTimeOffset> offsets;
        for (int i = 1; i <= 8; ++i) offsets["cam" + std::to_string(i)] = {0.001 * (v % 1000), 0.0006, 0.015};
        mcl::io::write_file_atomically(path, mcl::motion::time_offsets_to_yaml(offsets));
      },
      [](const std::string& text) {
        if (mcl::motion::parse_time_offsets_yaml(text).size() != 8) throw std::runtime_error("not 8 cameras");
      },
      kKills);
}
