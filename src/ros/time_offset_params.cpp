#include "multicam_localization/ros/time_offset_params.hpp"

#include "multicam_localization/motion/camera_observation.hpp"

#include <sys/stat.h>

#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mcl::ros_glue {

std::map<std::string, double> read_time_offset_params(const ros::NodeHandle& pnh, std::string* file_out,
                                                      std::map<std::string, motion::SavedTimeOffset>* saved_out,
                                                      double* saved_age_s_out) {
  std::map<std::string, double> offsets;
  pnh.getParam("time_offsets_s", offsets);
  for (const auto& [name, value] : offsets)
    if (!std::isfinite(value) || std::abs(value) > 10.0)
      throw std::invalid_argument("~time_offsets_s/" + name + " must be finite and within 10 s");
  const std::string file = pnh.param<std::string>("time_offsets_file", "");
  if (file_out) *file_out = file;
  // Saved estimates are the start values, unless a parameter names the camera.
  if (!file.empty()) {
    std::ifstream in(file);
    if (in) {
      std::stringstream text;
      text << in.rdbuf();
      for (const auto& [name, saved] : motion::parse_time_offsets_yaml(text.str()))
        if (offsets.emplace(name, saved.time_offset_s).second && saved_out) (*saved_out)[name] = saved;
      struct stat info {};
      if (saved_age_s_out && ::stat(file.c_str(), &info) == 0)
        *saved_age_s_out = static_cast<double>(std::time(nullptr) - info.st_mtime);
    }
  }
  return offsets;
}

}  // namespace mcl::ros_glue
