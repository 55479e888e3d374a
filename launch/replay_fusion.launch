<!-- Wheel odometry + the localizer on a bag's recorded marker observations (no detection): for
     replaying the fusion alone with other settings, as scripts/replay-fusion does. Needs in the bag:
     /<camera>/blobs, /<camera>/camera_info, /wheel_ticks and /tf_static (the calibrated cameras).
       roslaunch multicam_localization replay_fusion.launch bag:=run.bag [time_offset_hold_s:=0] -->
<launch>
  <arg name="bag"/>
  <arg name="cameras" default="[cam1, cam2, cam3, cam4]"/>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="marker_radius_m" default="0.06" doc="the marker sphere's radius (the sim's: 0.06)"/>
  <arg name="estimate_wheel_scale" default="true"/>
  <arg name="time_offset_hold_s" default="" doc="s; default: the localizer's"/>
  <arg name="time_offsets_file" default="" doc="per-camera time offsets the localizer starts from and saves (a warm start)"/>
  <arg name="record" default="" doc="also record /diagnostics and /localizer/pose to this bag"/>
  <arg name="play" default="true" doc="false: something else plays the bag (a test)"/>
  <arg name="rate" default="1.0"/>
  <param name="use_sim_time" value="true"/>
  <node if="$(arg play)" pkg="rosbag" type="play" name="player" required="true"
        args="$(eval '--clock --quiet --delay=3 --rate=' + str(arg('rate')) + ' ' + str(arg('bag')) + ' --topics /wheel_ticks /tf_static ' + ' '.join('/%s/blobs /%s/camera_info' % (c, c) for c in arg('cameras').strip('[]').replace(',', ' ').split()))"/>
  <include file="$(find multicam_localization)/launch/localization.launch">
    <arg name="robot_config" value="$(arg robot_config)"/>
    <arg name="cameras" value="$(arg cameras)"/>
    <arg name="marker_radius_m" value="$(arg marker_radius_m)"/>
    <arg name="estimate_wheel_scale" value="$(arg estimate_wheel_scale)"/>
    <arg name="time_offset_hold_s" value="$(arg time_offset_hold_s)"/>
    <arg name="time_offsets_file" value="$(arg time_offsets_file)"/>
  </include>
  <node if="$(eval record != '')" pkg="rosbag" type="record" name="recorder"
        args="-O $(arg record) /diagnostics /localizer/pose"/>
</launch>
