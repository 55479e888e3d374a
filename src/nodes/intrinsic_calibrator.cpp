// intrinsic_calibrator node: the multicam_localization/IntrinsicCalibrator nodelet
// (src/nodelets/intrinsic_calibrator_nodelet.cpp) in a process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "intrinsic_calibrator",
                                         "multicam_localization/IntrinsicCalibrator");
}
