// sim_lab node: the multicam_localization/SimLab nodelet (src/nodelets/sim_lab_nodelet.cpp) in a process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "sim_lab", "multicam_localization/SimLab");
}
