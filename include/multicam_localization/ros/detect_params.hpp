// ROS parameter parsing for the detector nodes (colour classes, regions of interest).
#pragma once

#include "multicam_localization/detect/blob_detector.hpp"

#include <xmlrpcpp/XmlRpcValue.h>

#include <vector>

namespace mcl::ros_glue {

// A list of {label, class_name, hue_min, hue_max, sat_min, sat_max, val_min, val_max} maps, as in
// config/blob_classes.yaml. label defaults to the list index; the bounds default to the full range.
// Throws std::runtime_error naming the entry and key that is wrong.
std::vector<detect::ColourClass> colour_classes_from_param(XmlRpc::XmlRpcValue& value);
// A list of [x, y, width, height] (full-resolution pixels). Throws std::runtime_error.
std::vector<cv::Rect> rois_from_param(XmlRpc::XmlRpcValue& value);

}  // namespace mcl::ros_glue
