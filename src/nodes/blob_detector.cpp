// blob_detector node: the multicam_localization/BlobDetector nodelet (src/nodelets/blob_detector_nodelet.cpp) in a
// process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "blob_detector", "multicam_localization/BlobDetector");
}
