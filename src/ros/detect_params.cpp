#include "multicam_localization/ros/detect_params.hpp"

#include <stdexcept>
#include <string>

namespace mcl::ros_glue {

namespace {
double number(XmlRpc::XmlRpcValue& v, const std::string& what) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  throw std::runtime_error(what + " must be a number");
}
int integer(XmlRpc::XmlRpcValue& entry, const char* key, int fallback, const std::string& who) {
  if (!entry.hasMember(key)) return fallback;
  const double d = number(entry[key], who + key);
  if (d != static_cast<int>(d)) throw std::runtime_error(who + key + " must be an integer");
  return static_cast<int>(d);
}
}  // namespace

std::vector<detect::ColourClass> colour_classes_from_param(XmlRpc::XmlRpcValue& value) {
  if (value.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw std::runtime_error("colour classes must be a list of maps (see config/blob_classes.yaml)");
  std::vector<detect::ColourClass> classes;
  for (int i = 0; i < value.size(); ++i) {
    XmlRpc::XmlRpcValue& e = value[i];
    const std::string who = "colour class " + std::to_string(i) + ": ";
    if (e.getType() != XmlRpc::XmlRpcValue::TypeStruct) throw std::runtime_error(who + "must be a map");
    detect::ColourClass c;
    c.label = integer(e, "label", i, who);
    if (!e.hasMember("class_name") || e["class_name"].getType() != XmlRpc::XmlRpcValue::TypeString)
      throw std::runtime_error(who + "class_name (a string) is required");
    c.class_name = static_cast<std::string>(e["class_name"]);
    c.hue_min = integer(e, "hue_min", 0, who);
    c.hue_max = integer(e, "hue_max", 179, who);
    c.sat_min = integer(e, "sat_min", 0, who);
    c.sat_max = integer(e, "sat_max", 255, who);
    c.val_min = integer(e, "val_min", 0, who);
    c.val_max = integer(e, "val_max", 255, who);
    if (e.hasMember("circularity_min")) c.circularity_min = number(e["circularity_min"], who + "circularity_min");
    if (e.hasMember("min_area_px2")) c.min_area_px2 = number(e["min_area_px2"], who + "min_area_px2");
    classes.push_back(c);
  }
  return classes;
}

std::vector<cv::Rect> rois_from_param(XmlRpc::XmlRpcValue& value) {
  if (value.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw std::runtime_error("rois must be a list of [x, y, width, height]");
  std::vector<cv::Rect> rois;
  for (int i = 0; i < value.size(); ++i) {
    const std::string who = "roi " + std::to_string(i);
    if (value[i].getType() != XmlRpc::XmlRpcValue::TypeArray || value[i].size() != 4)
      throw std::runtime_error(who + " must be [x, y, width, height]");
    int v[4];
    for (int k = 0; k < 4; ++k) v[k] = static_cast<int>(number(value[i][k], who));
    rois.emplace_back(v[0], v[1], v[2], v[3]);
  }
  return rois;
}

}  // namespace mcl::ros_glue
