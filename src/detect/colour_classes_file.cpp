#include "multicam_localization/detect/blob_detector.hpp"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

namespace mcl::detect {

std::vector<ColourClass> read_colour_classes_file(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot read colour classes '" + path + "': " + e.what());
  }
  const YAML::Node list = root["classes"] ? root["classes"] : root;
  if (!list.IsSequence()) throw std::runtime_error(path + ": expected a list 'classes' (see config/blob_classes.yaml)");
  std::vector<ColourClass> classes;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node e = list[i];
    ColourClass c;
    try {
      c.label = e["label"] ? e["label"].as<int>() : static_cast<int>(i);
      c.class_name = e["class_name"].as<std::string>();
      c.hue_min = e["hue_min"] ? e["hue_min"].as<int>() : 0;
      c.hue_max = e["hue_max"] ? e["hue_max"].as<int>() : 179;
      c.sat_min = e["sat_min"] ? e["sat_min"].as<int>() : 0;
      c.sat_max = e["sat_max"] ? e["sat_max"].as<int>() : 255;
      c.val_min = e["val_min"] ? e["val_min"].as<int>() : 0;
      c.val_max = e["val_max"] ? e["val_max"].as<int>() : 255;
      c.circularity_min = e["circularity_min"] ? e["circularity_min"].as<double>() : -1.0;
      c.min_area_px2 = e["min_area_px2"] ? e["min_area_px2"].as<double>() : -1.0;
    } catch (const std::exception& ex) {
      throw std::runtime_error(path + ": class " + std::to_string(i) + ": " + ex.what() +
                               " (class_name is required, bounds are integers)");
    }
    classes.push_back(c);
  }
  return classes;
}

}  // namespace mcl::detect
