// stereo_pair_publisher: publishes a stereo pair from image files with its calibration as a stereo
// camera driver would (left|right/image_raw + camera_info, same stamp), for demos and tests.
//   ~left_image, ~right_image: image files; ~stereo_calibration: stereo.yaml (left/right camera_info);
//   ~scale (1.0): resize images and calibration; ~rate_hz (5); ~frame_id ("stereo_left_optical").
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/image_encodings.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

int main(int argc, char** argv) {
  ros::init(argc, argv, "stereo_pair_publisher");
  ros::NodeHandle nh, pnh("~");
  const std::string left_path = pnh.param<std::string>("left_image", "");
  const std::string right_path = pnh.param<std::string>("right_image", "");
  const std::string calib_path = pnh.param<std::string>("stereo_calibration", "");
  const double scale = pnh.param("scale", 1.0);
  const double rate_hz = pnh.param("rate_hz", 5.0);
  const std::string frame_id = pnh.param<std::string>("frame_id", "stereo_left_optical");
  cv::Mat left = cv::imread(left_path, cv::IMREAD_COLOR), right = cv::imread(right_path, cv::IMREAD_COLOR);
  if (left.empty() || right.empty()) {
    ROS_FATAL("stereo_pair_publisher: cannot read ~left_image '%s' or ~right_image '%s'", left_path.c_str(),
              right_path.c_str());
    return 1;
  }
  mcl::stereo::StereoCalibration calib;
  try {
    calib = mcl::stereo::read_stereo_calibration_file(calib_path);
    if (calib.left.width != left.cols || calib.left.height != left.rows) {
      throw std::runtime_error("the calibration is for " + std::to_string(calib.left.width) + "x" +
                               std::to_string(calib.left.height) + " images, the files are " +
                               std::to_string(left.cols) + "x" + std::to_string(left.rows));
    }
    if (scale != 1.0) {
      calib = mcl::stereo::scale_calibration(calib, scale);
      cv::resize(left, left, cv::Size(calib.left.width, calib.left.height), 0, 0, cv::INTER_AREA);
      cv::resize(right, right, cv::Size(calib.right.width, calib.right.height), 0, 0, cv::INTER_AREA);
    }
  } catch (const std::exception& e) {
    ROS_FATAL("stereo_pair_publisher: ~stereo_calibration '%s': %s", calib_path.c_str(), e.what());
    return 1;
  }
  image_transport::ImageTransport it(nh);
  auto left_pub = it.advertise("left/image_raw", 1), right_pub = it.advertise("right/image_raw", 1);
  auto left_info_pub = nh.advertise<sensor_msgs::CameraInfo>("left/camera_info", 1);
  auto right_info_pub = nh.advertise<sensor_msgs::CameraInfo>("right/camera_info", 1);
  auto left_info = mcl::ros_glue::to_camera_info_msg(calib.left),
       right_info = mcl::ros_glue::to_camera_info_msg(calib.right);
  std_msgs::Header header;
  header.frame_id = frame_id;
  auto left_msg = cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, left).toImageMsg();
  auto right_msg = cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, right).toImageMsg();
  ROS_INFO("stereo_pair_publisher: %dx%d pair at %.1f Hz", left.cols, left.rows, rate_hz);
  ros::Rate rate(rate_hz);
  while (ros::ok()) {
    const ros::Time now = ros::Time::now();
    if (!now.isZero()) {  // under use_sim_time, wait for /clock
      for (auto* m : {left_msg.get(), right_msg.get()}) m->header.stamp = now;
      left_info.header = left_msg->header;
      right_info.header = left_msg->header;
      left_pub.publish(left_msg);
      right_pub.publish(right_msg);
      left_info_pub.publish(left_info);
      right_info_pub.publish(right_info);
    }
    ros::spinOnce();
    rate.sleep();
  }
  return 0;
}
