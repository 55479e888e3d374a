// stereo_pair_publisher node: the multicam_localization/StereoPairPublisher nodelet
// (src/nodelets/stereo_pair_publisher_nodelet.cpp) in a process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "stereo_pair_publisher",
                                         "multicam_localization/StereoPairPublisher");
}
