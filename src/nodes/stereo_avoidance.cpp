// stereo_avoidance node: the multicam_localization/StereoAvoidance nodelet (src/nodelets/stereo_avoidance_nodelet.cpp)
// in a process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "stereo_avoidance", "multicam_localization/StereoAvoidance");
}
