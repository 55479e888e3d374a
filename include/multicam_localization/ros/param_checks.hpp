// Strict reading of numeric node parameters: a value that is present must be a number inside its
// valid range, or the node refuses it with a message naming the parameter and the range (ros::param
// silently keeps the default for "fast" and dynamic_reconfigure silently clamps -15).
#pragma once

#include <ros/node_handle.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <string>

namespace mcl::ros_glue {

// ~name as a double in [min, max] (absent: `fallback`). Throws std::invalid_argument
// ("~rate_limit_hz = -15 is out of range: valid is [0, 120] (0: every frame)").
double checked_double_param(const ros::NodeHandle& pnh, const std::string& name, double fallback, double min,
                            double max, const std::string& meaning = "");
// Same for an integer parameter.
int checked_int_param(const ros::NodeHandle& pnh, const std::string& name, int fallback, int min, int max,
                      const std::string& meaning = "");

// The range check alone, for values that came another way (dynamic_reconfigure, a file).
void check_param_range(const std::string& name, double value, double min, double max, const std::string& meaning = "");

}  // namespace mcl::ros_glue

#include <boost/any.hpp>

#include <cmath>
#include <stdexcept>

namespace mcl::ros_glue {

// Checks every ~parameter a dynamic_reconfigure Config declares against the cfg's type and range
// before the Server starts (the Server would silently clamp -15 to 0 and keep the default for
// "fast"). Throws std::invalid_argument naming the parameter and its range.
template <class Config>
void check_params_against_cfg(const ros::NodeHandle& pnh) {
  for (const auto& d : Config::__getParamDescriptions__()) {
    boost::any lo, hi, fallback;
    d->getValue(Config::__getMin__(), lo);
    d->getValue(Config::__getMax__(), hi);
    d->getValue(Config::__getDefault__(), fallback);
    if (d->type == "double") {
      checked_double_param(pnh, d->name, boost::any_cast<double>(fallback), boost::any_cast<double>(lo),
                           boost::any_cast<double>(hi), d->description);
    } else if (d->type == "int") {
      checked_int_param(pnh, d->name, boost::any_cast<int>(fallback), boost::any_cast<int>(lo),
                        boost::any_cast<int>(hi), d->description);
    } else {
      XmlRpc::XmlRpcValue v;
      if (!pnh.getParam(d->name, v)) continue;
      const bool ok = d->type == "bool" ? v.getType() == XmlRpc::XmlRpcValue::TypeBoolean
                                        : v.getType() == XmlRpc::XmlRpcValue::TypeString;
      if (!ok) {
        throw std::invalid_argument(pnh.resolveName(d->name) + " must be a " + (d->type == "bool" ? "bool" : "string") +
                                    ", got a value of another type (" + d->description + ")");
      }
    }
  }
}

// The first double field of a reconfigure request that is not finite ("" if none): NaN passes
// dynamic_reconfigure's clamp, so a callback refuses it by name.
template <class Config>
std::string non_finite_field(const Config& config) {
  for (const auto& d : Config::__getParamDescriptions__()) {
    if (d->type != "double") continue;
    boost::any value;
    d->getValue(config, value);
    if (!std::isfinite(boost::any_cast<double>(value))) return d->name;
  }
  return "";
}

}  // namespace mcl::ros_glue
