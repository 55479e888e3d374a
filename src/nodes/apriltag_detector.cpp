// apriltag_detector node: the multicam_localization/AprilTagDetector nodelet
// (src/nodelets/apriltag_detector_nodelet.cpp) in a process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "apriltag_detector", "multicam_localization/AprilTagDetector");
}
