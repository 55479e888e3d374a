// Every node executable is this loader (image_pipeline's pattern): it runs the node's nodelet in a
// process of its own, the same code that a nodelet manager loads for zero-copy hand-off.
#pragma once

#include <nodelet/loader.h>
#include <ros/ros.h>

#include <exception>
#include <string>

namespace mcl::nodes {

// Returns the process exit code: 1 when the nodelet refused its configuration or did not load.
inline int run_nodelet_as_node(int argc, char** argv, const std::string& node_name, const std::string& nodelet_type) {
  ros::init(argc, argv, node_name);
  nodelet::Loader loader(false);  // no load/unload services: this process runs one nodelet
  bool loaded = false;
  try {
    loaded = loader.load(ros::this_node::getName(), nodelet_type, ros::names::getRemappings(), nodelet::V_string());
  } catch (const std::exception& e) {
    ROS_FATAL("%s: %s", node_name.c_str(), e.what());
  }
  if (!loaded) {
    ROS_FATAL("%s: the %s nodelet did not start (a FATAL above says why; else: is the workspace sourced?)",
              node_name.c_str(), nodelet_type.c_str());
    return 1;
  }
  ros::spin();
  return 0;
}

}  // namespace mcl::nodes
