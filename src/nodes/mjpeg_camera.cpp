// mjpeg_camera: one MJPEG-over-HTTP camera -> image_raw/compressed, image_raw, camera_info.
// The same class runs as the nodelet multicam_localization/MjpegCamera.
#include "multicam_localization/ros/mjpeg_camera.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "mjpeg_camera");
  ros::NodeHandle nh, pnh("~");
  mcl::ros_glue::MjpegCamera camera(nh, pnh);
  if (camera.parameters_refused()) return 1;  // the FATAL said which parameter and its range
  ros::spin();
  return 0;
}
