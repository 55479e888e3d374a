#include "lab_args.hpp"

#include "multicam_localization/motion/robot_params.hpp"

#include <algorithm>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace mcl::tools {

const char* const kLabArgsUsage =
    "[--cameras N] [--robot robot.yaml] [--timing NAME] [--appearance clean|lab] [--appearance-without PART,...] "
    "[--speed-mps V] "
    "[--blind-all-but CAM [--blind-from S] [--blind-until S]]";

sim::LabParams default_lab_from_args(const ParsedArgs& args) {
  const long n = args.get_int("cameras", 4);
  try {
    // Clamped to int (not to the lab's range: default_lab checks that and says so).
    return sim::LabParams::default_lab(
        static_cast<int>(std::clamp<long>(n, std::numeric_limits<int>::min(), std::numeric_limits<int>::max())));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--cameras: ") + e.what());
  }
}

void apply_lab_args(const ParsedArgs& args, sim::LabParams& config) {
  // The robot's drive and marker offset from the file the nodes read (config/robot.yaml).
  if (args.has("robot")) {
    try {
      config.robot.drive = motion::read_robot_params_file(args.get("robot"));
    } catch (const std::exception& e) {
      throw UsageError(std::string("--robot: ") + e.what());
    }
  }
  try {
    if (args.has("timing")) config.timing = sim::timing_preset_from_name(args.get("timing"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--timing: ") + e.what());
  }
  try {
    if (args.has("appearance")) config.set_appearance(sim::appearance_preset_from_name(args.get("appearance")));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--appearance: ") + e.what());
  }
  if (args.has("appearance-without")) {
    if (!config.appearance.enabled()) throw UsageError("--appearance-without: needs --appearance lab");
    std::vector<std::string> parts;
    std::stringstream list(args.get("appearance-without"));
    for (std::string part; std::getline(list, part, ',');)
      if (!part.empty()) parts.push_back(part);
    try {
      sim::remove_appearance_parts(config.appearance, parts);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--appearance-without: ") + e.what());
    }
  }
  try {
    if (args.has("speed-mps")) config.set_path_speed(args.get_double("speed-mps", 0.0));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--speed-mps: ") + e.what());
  }
  if (args.has("blind-all-but")) {
    config.one_camera_stretch.camera = args.get("blind-all-but");
    config.one_camera_stretch.start_s = args.get_double("blind-from", 20.0);
    config.one_camera_stretch.end_s = args.get_double("blind-until", 26.0);
    std::string names;
    bool found = false;
    for (const auto& c : config.cameras) {
      names += (names.empty() ? "" : ", ") + c.name;
      found = found || c.name == config.one_camera_stretch.camera;
    }
    if (!found)
      throw UsageError("--blind-all-but: '" + config.one_camera_stretch.camera + "' is not a camera of the lab (" +
                       names + ")");
    if (!(config.one_camera_stretch.end_s > config.one_camera_stretch.start_s &&
          config.one_camera_stretch.start_s >= 0.0))
      throw UsageError("--blind-from / --blind-until: need 0 <= from < until");
  } else if (args.has("blind-from") || args.has("blind-until")) {
    throw UsageError("--blind-from / --blind-until need --blind-all-but CAM");
  }
  const std::string problem = config.validate();
  if (!problem.empty()) throw UsageError(problem);
}

std::vector<OptionSpec> lab_arg_specs() {
  std::string part_names;
  for (const auto& name : sim::appearance_part_names()) part_names += (part_names.empty() ? "" : ", ") + name;
  return {{"cameras", "N",
           "cameras in the simulated lab, 1.." + std::to_string(sim::LabParams::kMaxDefaultCameras) +
               " (default 4, cam1..cam4 in the corners; cam5..cam8 in the middles of the walls)"},
          {"robot", "FILE",
           "the robot's drive and marker offset from this robot.yaml (the file the nodes read; default: the lab "
           "robot, config/robot.yaml's numbers)"},
          {"timing", "NAME",
           "camera timing: free-running (default: own clocks and phases, 40 +- 15 ms latency, clocks off by up to "
           "+-50 ms, cam2 sends no timestamp, 1 % drops) or synchronized (one trigger, exact stamps)"},
          {"appearance", "NAME",
           "clean (one steady light, identical cameras) or lab (per-camera exposure and white balance with drift, a "
           "light switched off at 20 s, daylight ramp, specular marker, objects and a walking person in the marker's "
           "colour, people walking past cam1 and cam3, 30 ms rolling shutter); default lab for mcloc evaluate, clean "
           "for mcloc sim"},
          {"appearance-without", "PART,...",
           "the lab appearance without these parts, to see what each costs: " + part_names +
               " (person: the walker in the marker's colour)"},
          {"speed-mps", "V", "drive the scripted path with this top speed, (0, 1] m/s (default 0.16)"},
          {"blind-all-but", "CAM",
           "a one-camera stretch: every other camera sees no robot from --blind-from to --blind-until"},
          {"blind-from", "S", "start of the one-camera stretch in s of sim time (default 20)"},
          {"blind-until", "S", "end of the one-camera stretch (default 26)"}};
}

std::vector<OptionSpec> with_lab_args(std::vector<OptionSpec> options) {
  for (auto& o : lab_arg_specs()) options.push_back(o);
  return options;
}

}  // namespace mcl::tools
