// stereo_pair_publisher: publishes a stereo pair from image files with its calibration as a stereo
// camera driver would (left|right/image_raw + camera_info, same stamp), for demos and tests.
//   ~left_image, ~right_image: image files; ~stereo_calibration: stereo.yaml (left/right camera_info);
//   ~scale (1.0): resize images and calibration; ~rate_hz (5); ~frame_id ("stereo_left_optical").
#include "body_nodelet.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/image_encodings.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>

#include <stdexcept>

namespace mcl::nodelets {

class StereoPairPublisher {
 public:
  StereoPairPublisher(ros::NodeHandle& nh, ros::NodeHandle& pnh) : it_(nh) {
    const std::string left_path = pnh.param<std::string>("left_image", "");
    const std::string right_path = pnh.param<std::string>("right_image", "");
    const std::string calib_path = pnh.param<std::string>("stereo_calibration", "");
    const double scale = pnh.param("scale", 1.0);
    const double rate_hz = pnh.param("rate_hz", 5.0);
    if (!(rate_hz > 0.0 && rate_hz <= 1000.0))
      throw std::invalid_argument("~rate_hz must be in (0, 1000] Hz, got " + std::to_string(rate_hz));
    cv::Mat left = cv::imread(left_path, cv::IMREAD_COLOR), right = cv::imread(right_path, cv::IMREAD_COLOR);
    if (left.empty() || right.empty())
      throw std::invalid_argument("cannot read ~left_image '" + left_path + "' or ~right_image '" + right_path + "'");
    stereo::StereoCalibration calib;
    try {
      calib = stereo::read_stereo_calibration_file(calib_path);
      if (calib.left.width != left.cols || calib.left.height != left.rows) {
        throw std::runtime_error("the calibration is for " + std::to_string(calib.left.width) + "x" +
                                 std::to_string(calib.left.height) + " images, the files are " +
                                 std::to_string(left.cols) + "x" + std::to_string(left.rows));
      }
      if (scale != 1.0) {
        calib = stereo::scale_calibration(calib, scale);
        cv::resize(left, left, cv::Size(calib.left.width, calib.left.height), 0, 0, cv::INTER_AREA);
        cv::resize(right, right, cv::Size(calib.right.width, calib.right.height), 0, 0, cv::INTER_AREA);
      }
    } catch (const std::exception& e) {
      throw std::invalid_argument("~stereo_calibration '" + calib_path + "': " + e.what());
    }
    left_pub_ = it_.advertise("left/image_raw", 1);
    right_pub_ = it_.advertise("right/image_raw", 1);
    left_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("left/camera_info", 1);
    right_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("right/camera_info", 1);
    left_info_ = ros_glue::to_camera_info_msg(calib.left);
    right_info_ = ros_glue::to_camera_info_msg(calib.right);
    std_msgs::Header header;
    header.frame_id = pnh.param<std::string>("frame_id", "stereo_left_optical");
    left_msg_ = cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, left).toImageMsg();
    right_msg_ = cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, right).toImageMsg();
    ROS_INFO("stereo_pair_publisher: %dx%d pair at %.1f Hz", left.cols, left.rows, rate_hz);
    // A ROS-time timer: under use_sim_time it waits for /clock.
    timer_ = nh.createTimer(ros::Duration(1.0 / rate_hz), [this](const ros::TimerEvent&) { publish(); });
  }

 private:
  void publish() {
    const ros::Time now = ros::Time::now();
    if (now.isZero()) return;
    for (auto* m : {left_msg_.get(), right_msg_.get()}) m->header.stamp = now;
    left_info_.header = left_msg_->header;
    right_info_.header = left_msg_->header;
    // Copies: a subscriber in the same manager keeps the message it got.
    left_pub_.publish(boost::make_shared<sensor_msgs::Image>(*left_msg_));
    right_pub_.publish(boost::make_shared<sensor_msgs::Image>(*right_msg_));
    left_info_pub_.publish(left_info_);
    right_info_pub_.publish(right_info_);
  }

  image_transport::ImageTransport it_;
  image_transport::Publisher left_pub_, right_pub_;
  ros::Publisher left_info_pub_, right_info_pub_;
  sensor_msgs::CameraInfo left_info_, right_info_;
  sensor_msgs::ImagePtr left_msg_, right_msg_;
  ros::Timer timer_;
};

class StereoPairPublisherNodelet : public BodyNodelet<StereoPairPublisher> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::StereoPairPublisherNodelet, nodelet::Nodelet)
