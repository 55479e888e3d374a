// static_transform_publisher: publishes one static transform on /tf_static, with the same
// command line as tf2_ros' tool of that name (Debian packages tf2_ros' library but not that
// executable). Used for base_link -> marker and other fixed robot frames.
//   static_transform_publisher x y z yaw pitch roll parent_frame child_frame
//   static_transform_publisher x y z qx qy qz qw parent_frame child_frame
//   static_transform_publisher parent_frame child_frame _robot_config:=<robot.yaml>
// The last form publishes base_link -> marker from robot.yaml's marker_height_m (and optional
// marker_offset_x_m / marker_offset_y_m), so that file stays the one source of the robot's numbers.
#include "multicam_localization/motion/robot_params.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

namespace {

// The marker offset of robot.yaml as the x y z yaw pitch roll ahead of the two frame names;
// false (logged) when the file does not read.
bool add_marker_offset_args(const std::string& robot_config, std::vector<std::string>& args) {
  try {
    const Eigen::Vector3d t = mcl::motion::read_robot_params_file(robot_config).marker_offset_m;
    args.insert(args.begin(), {std::to_string(t.x()), std::to_string(t.y()), std::to_string(t.z()), "0", "0", "0"});
  } catch (const std::exception& e) {
    ROS_FATAL("static_transform_publisher: %s", e.what());
    return false;
  }
  return true;
}

// The transform of an 8- or 9-word command line (stamp left unset); empty (logged) when a number
// does not parse or the quaternion is zero.
std::optional<geometry_msgs::TransformStamped> transform_from_args(const std::vector<std::string>& args) {
  std::vector<double> v;
  for (size_t i = 0; i + 2 < args.size(); ++i) {
    char* end = nullptr;
    v.push_back(std::strtod(args[i].c_str(), &end));
    if (end == args[i].c_str() || *end != '\0') {
      ROS_FATAL("static_transform_publisher: '%s' is not a number", args[i].c_str());
      return std::nullopt;
    }
  }
  geometry_msgs::TransformStamped tf;
  tf.header.frame_id = args[args.size() - 2];
  tf.child_frame_id = args[args.size() - 1];
  tf.transform.translation.x = v[0];
  tf.transform.translation.y = v[1];
  tf.transform.translation.z = v[2];
  tf2::Quaternion q;
  if (v.size() == 6) {
    q.setRPY(v[5], v[4], v[3]);
  } else {
    q = tf2::Quaternion(v[3], v[4], v[5], v[6]);
    if (q.length2() < 1e-12) {
      ROS_FATAL("static_transform_publisher: the quaternion is zero");
      return std::nullopt;
    }
    q.normalize();
  }
  tf.transform.rotation.x = q.x();
  tf.transform.rotation.y = q.y();
  tf.transform.rotation.z = q.z();
  tf.transform.rotation.w = q.w();
  return tf;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "static_transform_publisher", ros::init_options::AnonymousName);
  std::vector<std::string> args;
  ros::removeROSArgs(argc, argv, args);
  args.erase(args.begin());
  std::string robot_config;
  ros::NodeHandle("~").getParam("robot_config", robot_config);
  if (args.size() == 2 && !robot_config.empty() && !add_marker_offset_args(robot_config, args)) return 2;
  if (args.size() != 8 && args.size() != 9) {
    ROS_FATAL(
        "usage: static_transform_publisher x y z yaw pitch roll parent child  (or x y z qx qy qz qw parent child,"
        " or parent child _robot_config:=robot.yaml for the marker offset)");
    return 2;
  }
  std::optional<geometry_msgs::TransformStamped> tf = transform_from_args(args);
  if (!tf) return 2;
  ros::NodeHandle nh;  // starts the node and its clock: without it waitForValid never returns
  ros::Time::waitForValid();
  tf->header.stamp = ros::Time::now();
  tf2_ros::StaticTransformBroadcaster broadcaster;
  broadcaster.sendTransform(*tf);
  ROS_INFO("static_transform_publisher: %s -> %s", tf->header.frame_id.c_str(), tf->child_frame_id.c_str());
  ros::spin();
  return 0;
}
