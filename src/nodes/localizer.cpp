// localizer node: the multicam_localization/Localizer nodelet (src/nodelets/localizer_nodelet.cpp) in a process of its
// own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "localizer", "multicam_localization/Localizer");
}
