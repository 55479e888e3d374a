// The core library must build and run without ROS: no file under include/multicam_localization/
// (except ros/) or src/<core module>/ may include a ROS header.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

namespace fs = std::filesystem;

namespace {

const std::set<std::string> kCoreModules = {"camera", "ingest", "detect", "calib", "geometry", "motion", "stereo", "sim", "common"};

// Top-level include directories that belong to ROS packages (Debian installs them all in /usr/include).
const std::set<std::string> kRosIncludeRoots = {
    "ros", "roscpp", "rosbag", "rosconsole", "std_msgs", "std_srvs", "geometry_msgs", "sensor_msgs", "nav_msgs",
    "stereo_msgs", "diagnostic_msgs", "diagnostic_updater", "tf", "tf2", "tf2_ros", "tf2_msgs", "tf2_geometry_msgs",
    "tf2_eigen", "message_filters", "cv_bridge", "image_transport", "camera_info_manager",
    "camera_calibration_parsers", "dynamic_reconfigure", "nodelet", "pluginlib", "rostest", "xmlrpcpp", "actionlib"};

std::vector<std::string> violations_in(const fs::path& file) {
  static const std::regex include_re(R"(^\s*#\s*include\s*[<"]([^/>"]+)/([^>"]*)[>"])");
  std::vector<std::string> found;
  std::ifstream in(file);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::smatch m;
    if (!std::regex_search(line, m, include_re)) continue;
    const std::string root = m[1];
    const std::string rest = m[2];
    // Generated message headers of this package live in include/multicam_localization/<Msg>.h.
    const bool own_message = root == "multicam_localization" && rest.find('/') == std::string::npos;
    const bool own_ros_glue = root == "multicam_localization" && rest.rfind("ros/", 0) == 0;
    if (kRosIncludeRoots.count(root) || own_message || own_ros_glue) {
      found.push_back(file.string() + ":" + std::to_string(number) + ": " + line);
    }
  }
  return found;
}

}  // namespace

TEST(CoreIsRosFree, NoRosIncludesInCoreSources) {
  const fs::path root(MCL_SOURCE_DIR);
  std::vector<std::string> violations;
  size_t files = 0;
  for (const auto& module : kCoreModules) {
    for (const fs::path& dir : {root / "src" / module, root / "include" / "multicam_localization" / module}) {
      if (!fs::exists(dir)) continue;
      for (const auto& entry : fs::recursive_directory_iterator(dir)) {
        if (!entry.is_regular_file()) continue;
        ++files;
        for (auto& v : violations_in(entry.path())) violations.push_back(v);
      }
    }
  }
  EXPECT_GT(files, 0u);
  for (const auto& v : violations) ADD_FAILURE() << "ROS include in the core: " << v;
}

TEST(CoreIsRosFree, DetectorCatchesARosInclude) {
  // The scanner itself must fire on a ROS include, or the test above proves nothing.
  const fs::path tmp = fs::path(::testing::TempDir()) / "mcl_fake_core.cpp";
  std::ofstream(tmp) << "#include <vector>\n#include <ros/ros.h>\n#include \"multicam_localization/Observations.h\"\n";
  EXPECT_EQ(violations_in(tmp).size(), 2u);
  fs::remove(tmp);
}
