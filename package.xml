<?xml version="1.0"?>
<package format="3">
  <name>multicam_localization</name>
  <version>0.1.0</version>
  <description>
    Localizes a mobile robot in a lab from several fixed cameras streaming MJPEG, fuses the visual
    fixes with wheel odometry, and adds stereo obstacle avoidance. A ROS-free core library holds
    every algorithm; the nodes are thin; the mcloc tool runs every capability offline.
  </description>
  <maintainer email="dev@multicam-localization.invalid">multicam_localization developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>stereo_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>tf2_eigen</depend>
  <depend>message_filters</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>
  <depend>camera_info_manager</depend>
  <depend>camera_calibration_parsers</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>nodelet</depend>
  <depend>roslib</depend>

  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <depend>ceres-solver</depend>
  <depend>apriltag</depend>
  <depend>libcurl</depend>
  <depend>libturbojpeg</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>cpp-httplib</depend>

  <exec_depend>rosbag</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rostopic</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <!-- test/rostest/real_lab: ffmpeg is the third-party MJPEG server; rosservice is the documented call -->
  <test_depend>ffmpeg</test_depend>
  <test_depend>rosservice</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
