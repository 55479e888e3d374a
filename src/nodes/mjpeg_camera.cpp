// mjpeg_camera node: the multicam_localization/MjpegCamera nodelet (src/nodelets/mjpeg_camera_nodelet.cpp) in a process
// of its own.
#include "nodelet_node.hpp"

int main(int argc, char** argv) {
  return mcl::nodes::run_nodelet_as_node(argc, argv, "mjpeg_camera", "multicam_localization/MjpegCamera");
}
