#include "multicam_localization/ros/param_checks.hpp"

#include <xmlrpcpp/XmlRpcValue.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mcl::ros_glue {

namespace {

std::string text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string range_text(double min, double max, const std::string& meaning) {
  std::string r = "valid is [" + text(min) + ", " + text(max) + "]";
  if (!meaning.empty()) r += " (" + meaning + ")";
  return r;
}

// A parameter value as a user wrote it ("fast", not <value>fast</value>).
std::string shown(XmlRpc::XmlRpcValue& v) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString) return static_cast<std::string>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeBoolean) return static_cast<bool>(v) ? "true" : "false";
  return v.toXml();
}

std::string full_name(const ros::NodeHandle& pnh, const std::string& name) { return pnh.resolveName(name); }

}  // namespace

void check_param_range(const std::string& name, double value, double min, double max, const std::string& meaning) {
  if (!std::isfinite(value) || value < min || value > max) {
    throw std::invalid_argument(name + " = " + text(value) + " is out of range: " + range_text(min, max, meaning));
  }
}

double checked_double_param(const ros::NodeHandle& pnh, const std::string& name, double fallback, double min,
                            double max, const std::string& meaning) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(name, v)) return fallback;
  double value = 0;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    value = static_cast<double>(v);
  } else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    value = static_cast<int>(v);
  } else {
    throw std::invalid_argument(full_name(pnh, name) + " must be a number, got '" + shown(v) +
                                "': " + range_text(min, max, meaning));
  }
  check_param_range(full_name(pnh, name), value, min, max, meaning);
  return value;
}

int checked_int_param(const ros::NodeHandle& pnh, const std::string& name, int fallback, int min, int max,
                      const std::string& meaning) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(name, v)) return fallback;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeInt) {
    throw std::invalid_argument(full_name(pnh, name) + " must be an integer, got '" + shown(v) +
                                "': " + range_text(min, max, meaning));
  }
  const int value = static_cast<int>(v);
  check_param_range(full_name(pnh, name), value, min, max, meaning);
  return value;
}

}  // namespace mcl::ros_glue
