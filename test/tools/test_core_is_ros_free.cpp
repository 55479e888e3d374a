// The core library must build and run without ROS: no file under include/multicam_localization/
// (except ros/) or src/<core module>/ may include a ROS header. The module list is CMake's
// (MCL_CORE_MODULES, the one that builds libmulticam_localization_core). Debian installs the ROS
// headers in /usr/include, so the compiler finds them without catkin's include directories: the
// build alone cannot prove the core ROS-free, this scan does.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

// CMake passes the list comma-separated.
std::vector<std::string> core_modules() {
  std::vector<std::string> modules;
  std::string list = MCL_CORE_MODULES;
  for (size_t start = 0; start <= list.size();) {
    const size_t end = std::min(list.find(',', start), list.size());
    if (end > start) modules.push_back(list.substr(start, end - start));
    start = end + 1;
  }
  return modules;
}

// Folders of src/ that are not core modules.
const std::set<std::string> kNonCoreSourceDirs = {"ros", "nodes", "nodelets", "tools"};

// Top-level include directories that belong to ROS packages (Debian installs them all in /usr/include).
const std::set<std::string> kRosIncludeRoots = {"ros",
                                                "roscpp",
                                                "rosbag",
                                                "rosconsole",
                                                "std_msgs",
                                                "std_srvs",
                                                "geometry_msgs",
                                                "sensor_msgs",
                                                "nav_msgs",
                                                "stereo_msgs",
                                                "diagnostic_msgs",
                                                "diagnostic_updater",
                                                "tf",
                                                "tf2",
                                                "tf2_ros",
                                                "tf2_msgs",
                                                "tf2_geometry_msgs",
                                                "tf2_eigen",
                                                "message_filters",
                                                "cv_bridge",
                                                "image_transport",
                                                "camera_info_manager",
                                                "camera_calibration_parsers",
                                                "dynamic_reconfigure",
                                                "nodelet",
                                                "pluginlib",
                                                "rostest",
                                                "xmlrpcpp",
                                                "actionlib"};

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
  const auto modules = core_modules();
  ASSERT_GE(modules.size(), 8u) << "MCL_CORE_MODULES: " << MCL_CORE_MODULES;
  for (const auto& module : modules) {
    for (const fs::path& dir : {root / "src" / module, root / "include" / "multicam_localization" / module}) {
      if (!fs::is_directory(dir)) {
        ADD_FAILURE() << "core module " << module << " has no folder " << dir;
        continue;
      }
      size_t in_dir = 0;
      for (const auto& entry : fs::recursive_directory_iterator(dir)) {
        if (!entry.is_regular_file()) continue;
        ++in_dir;
        for (auto& v : violations_in(entry.path())) violations.push_back(v);
      }
      EXPECT_GT(in_dir, 0u) << dir << " is empty";
      files += in_dir;
    }
  }
  EXPECT_GT(files, modules.size());
  for (const auto& v : violations) ADD_FAILURE() << "ROS include in the core: " << v;
}

TEST(CoreIsRosFree, EverySourceFolderIsACoreModuleOrRosGlue) {
  // A new folder in src/ is either in CMake's core list (and scanned above) or one of the ROS
  // folders: it cannot escape the scan.
  const auto modules = core_modules();
  const std::set<std::string> core(modules.begin(), modules.end());
  size_t folders = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(MCL_SOURCE_DIR) / "src")) {
    if (!entry.is_directory()) continue;
    ++folders;
    const std::string name = entry.path().filename().string();
    EXPECT_TRUE(core.count(name) || kNonCoreSourceDirs.count(name))
        << "src/" << name << " is neither in MCL_CORE_MODULES nor a ROS folder";
  }
  EXPECT_EQ(folders, core.size() + kNonCoreSourceDirs.size());
}

TEST(CoreIsRosFree, DetectorCatchesARosInclude) {
  // The scanner itself must fire on a ROS include, or the test above proves nothing.
  const fs::path tmp = fs::path(::testing::TempDir()) / "mcl_fake_core.cpp";
  std::ofstream(tmp) << "#include <vector>\n#include <ros/ros.h>\n#include \"multicam_localization/Observations.h\"\n";
  EXPECT_EQ(violations_in(tmp).size(), 2u);
  fs::remove(tmp);
}

// The core modules include each other one way (a layered library, as apriltag's or OpenVINS' are):
// a cycle (detect including geometry while geometry includes detect) means a concept sits in the
// wrong module. Every #include "multicam_localization/<module>/..." is an edge; none may close a loop.
TEST(CoreModules, IncludeEachOtherOneWay) {
  const fs::path root(MCL_SOURCE_DIR);
  const auto modules = core_modules();
  const std::set<std::string> core(modules.begin(), modules.end());
  std::map<std::string, std::set<std::string>> uses;
  const std::regex include_re(R"re(#include\s+"multicam_localization/(\w+)/)re");
  size_t edges = 0;
  for (const auto& module : modules) {
    for (const fs::path& dir : {root / "src" / module, root / "include" / "multicam_localization" / module}) {
      if (!fs::is_directory(dir)) continue;  // reported by NoRosIncludesInCoreSources
      for (const auto& entry : fs::recursive_directory_iterator(dir)) {
        if (!entry.is_regular_file()) continue;
        std::ifstream in(entry.path());
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        for (std::sregex_iterator it(text.begin(), text.end(), include_re), end; it != end; ++it) {
          const std::string used = (*it)[1];
          if (used != module && core.count(used) && uses[module].insert(used).second) ++edges;
        }
      }
    }
  }
  EXPECT_GT(edges, modules.size()) << "the scan found too few includes to mean anything";
  // Depth-first search; a module met again while still on the path closes a cycle.
  std::map<std::string, int> state;  // 0 unseen, 1 on the path, 2 done
  std::vector<std::string> path;
  std::function<void(const std::string&)> visit = [&](const std::string& m) {
    state[m] = 1;
    path.push_back(m);
    for (const auto& next : uses[m]) {
      if (state[next] == 1) {
        std::string loop;
        for (auto it = std::find(path.begin(), path.end(), next); it != path.end(); ++it) loop += *it + " -> ";
        ADD_FAILURE() << "core modules include each other in a cycle: " << loop << next;
      } else if (state[next] == 0) {
        visit(next);
      }
    }
    path.pop_back();
    state[m] = 2;
  };
  for (const auto& m : modules)
    if (state[m] == 0) visit(m);
}
