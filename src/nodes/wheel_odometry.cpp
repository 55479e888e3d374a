// wheel_odometry node: the multicam_localization/WheelOdometry nodelet (src/nodelets/wheel_odometry_nodelet.cpp) in a
// process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "wheel_odometry", "multicam_localization/WheelOdometry");
}
