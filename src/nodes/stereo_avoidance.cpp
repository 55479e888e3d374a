// stereo_avoidance: disparity and a 3x3 escape-direction grid from a stereo pair (see
// mcl::ros_glue::StereoAvoidance; the nodelet multicam_localization/StereoAvoidance is the same).
#include "multicam_localization/ros/stereo_avoidance.hpp"

#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "stereo_avoidance");
  ros::NodeHandle nh, pnh("~");
  mcl::ros_glue::StereoAvoidance node(nh, pnh);
  ros::spin();
  return 0;
}
