<!-- Wheel odometry + fusion (REP-105: map -> odom from the localizer, odom -> base_link from the
     wheel odometry). Inputs: wheel_ticks (msg/WheelTicks), pose (PoseWithCovarianceStamped in map
     from the triangulator), or with cameras:=[...] each camera's blobs + camera_info + tf at their
     own stamps. Robot parameters: config/robot.yaml. With manager:=NAME both run as nodelets
     (multicam_localization/WheelOdometry, /Localizer) in the nodelet manager NAME (started here
     when start_manager is true), else as nodes. -->
<launch>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="fixes" default="pose" doc="topic of the triangulator's PoseWithCovarianceStamped fixes"/>
  <arg name="initial_yaw_rad" default="0.0"/>
  <arg name="initial_yaw_std_rad" default="3.14" doc="unknown: the localizer takes the yaw from the motion once the robot moved 0.1 m"/>
  <arg name="cameras" default="" doc="e.g. [cam1, cam2]: use each camera's marker observations at their own stamps (free-running cameras) instead of the triangulator's fixes"/>
  <arg name="observations_topic" default="blobs"/>
  <arg name="class_name" default="head"/>
  <arg name="marker_radius_m" default="" doc="the marker is a sphere of this radius (its blob centroid offset is modelled); default: robot_config's marker_radius_m"/>
  <arg name="estimate_wheel_scale" default="true" doc="estimate each wheel's scale error as filter states (docs/motion.md)"/>
  <arg name="time_offsets_file" default="" doc="per-camera time offsets, read at start and saved every 10 s (beside the extrinsics)"/>
  <arg name="save_time_offsets" default="true" doc="false: time_offsets_file is only read (a replay starting from a lab's saved file)"/>
  <arg name="time_offset_hold_s" default="" doc="after a start from the cameras the time offsets are held this long while the pose settles (s); default: the localizer's (5)"/>

  <arg name="manager" default="" doc="a nodelet manager's name: run both as nodelets in it (empty: as nodes)"/>
  <arg name="start_manager" default="false" doc="with manager: start that manager here"/>
  <node if="$(eval manager != '' and start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>

  <node pkg="$(eval 'nodelet' if manager else 'multicam_localization')" type="$(eval 'nodelet' if manager else 'wheel_odometry')"
        name="wheel_odometry" output="screen" args="$(eval 'load multicam_localization/WheelOdometry ' + manager if manager else '')">
    <param name="robot_config" value="$(arg robot_config)"/>
    <param name="publish_tf" value="true"/>
  </node>

  <node pkg="$(eval 'nodelet' if manager else 'multicam_localization')" type="$(eval 'nodelet' if manager else 'localizer')"
        name="localizer" output="screen" args="$(eval 'load multicam_localization/Localizer ' + manager if manager else '')">
    <param name="robot_config" value="$(arg robot_config)"/>
    <param name="initial_yaw_rad" value="$(arg initial_yaw_rad)"/>
    <param name="initial_yaw_std_rad" value="$(arg initial_yaw_std_rad)"/>
    <remap from="pose" to="$(arg fixes)"/>
    <rosparam if="$(eval cameras != '')" param="cameras" subst_value="true">$(arg cameras)</rosparam>
    <param name="observations_topic" value="$(arg observations_topic)"/>
    <param name="class_name" value="$(arg class_name)"/>
    <rosparam command="load" file="$(arg robot_config)"/>
    <param if="$(eval marker_radius_m != '')" name="marker_radius_m" value="$(arg marker_radius_m)"/>
    <param name="time_offsets_file" value="$(arg time_offsets_file)"/>
    <param name="save_time_offsets" value="$(arg save_time_offsets)"/>
    <param if="$(eval time_offset_hold_s != '')" name="time_offset_hold_s" value="$(arg time_offset_hold_s)"/>
    <param name="estimate_wheel_scale" value="$(arg estimate_wheel_scale)"/>
  </node>
</launch>
