// apriltag_detector node: runs the multicam_localization/AprilTagDetector nodelet in its own process (the same code as
// the nodelet; load that into a camera's nodelet manager for zero-copy images instead).
#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "apriltag_detector");
  nodelet::Loader loader(false);
  const nodelet::M_string remappings(ros::names::getRemappings());
  if (!loader.load(ros::this_node::getName(), "multicam_localization/AprilTagDetector", remappings,
                   nodelet::V_string())) {
    ROS_FATAL(
        "apriltag_detector: could not load the multicam_localization/AprilTagDetector nodelet (a FATAL above says why; "
        "else: is the workspace sourced?)");
    return 1;
  }
  ros::spin();
  return 0;
}
