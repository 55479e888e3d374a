<!-- Wheel odometry + fusion (REP-105: map -> odom from the localizer, odom -> base_link from the
     wheel odometry). Inputs: wheel_ticks (msg/WheelTicks), pose (PoseWithCovarianceStamped in map
     from the triangulator). Robot parameters: config/robot.yaml. -->
<launch>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="fixes" default="pose" doc="topic of the triangulator's PoseWithCovarianceStamped fixes"/>
  <arg name="initial_yaw_rad" default="0.0"/>
  <arg name="initial_yaw_std_rad" default="3.14" doc="unknown: the localizer takes the yaw from the motion once the robot moved 0.1 m"/>

  <node pkg="multicam_localization" type="wheel_odometry" name="wheel_odometry" output="screen">
    <param name="robot_config" value="$(arg robot_config)"/>
    <param name="publish_tf" value="true"/>
  </node>

  <node pkg="multicam_localization" type="localizer" name="localizer" output="screen">
    <param name="robot_config" value="$(arg robot_config)"/>
    <param name="initial_yaw_rad" value="$(arg initial_yaw_rad)"/>
    <param name="initial_yaw_std_rad" value="$(arg initial_yaw_std_rad)"/>
    <remap from="pose" to="$(arg fixes)"/>
  </node>
</launch>
