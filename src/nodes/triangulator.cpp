// triangulator node: the multicam_localization/Triangulator nodelet (src/nodelets/triangulator_nodelet.cpp) in a
// process of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "triangulator", "multicam_localization/Triangulator");
}
