<!-- Replays a bag of */image_raw/compressed + */camera_info + wheel_ticks (+ ground truth when it was
     recorded from the sim) under use_sim_time and re-runs detection, triangulation and fusion:
       roslaunch multicam_localization replay.launch bag:=/path/to/run.bag [rate:=1.0] [report:=true]
     The extrinsics come from the bag's /tf_static (recorded) unless calibrate:=true. -->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="camera_names" default="cam1 cam2 cam3 cam4" doc="the bag's cameras (space-separated, any number)"/>
  <arg name="camera_list" value="$(eval str(arg('camera_names').split()))"/>
  <arg name="report" default="false" doc="write a report against the bag's ground truth (sim bags)"/>
  <arg name="report_dir" default="$(env HOME)/multicam_localization_replay-report"/>
  <arg name="duration_s" default="1e9"/>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="marker_radius_m" default="0.0" doc="spherical marker radius for the triangulator's centroid correction (0.06 for sim bags)"/>
  <arg name="per_camera_fusion" default="true" doc="the localizer uses each camera's blobs at their own stamps (free-running cameras); false: the triangulator's fixes"/>
  <arg name="time_offsets_file" default="" doc="per-camera time offsets the localizer starts from and saves"/>
  <arg name="save_time_offsets" default="true" doc="false: time_offsets_file is only read (the lab's file stays as it was)"/>
  <arg name="time_offset_hold_s" default="" doc="the localizer holds the time offsets this long after its start (s); default: the localizer's"/>
  <param name="use_sim_time" value="true"/>

  <arg name="play" default="true" doc="false: something else plays the bag (a test that rewrites it first)"/>
  <node if="$(arg play)" pkg="rosbag" type="play" name="player" required="true" output="screen"
        args="--clock --quiet --rate=$(arg rate) --delay=2 $(arg bag)"/>

  <!-- Detection per replayed camera: the bag's image_raw/compressed, decoded by the blob detector. -->
  <include file="$(find multicam_localization)/launch/lab_cameras.launch">
    <arg name="camera_names" value="$(arg camera_names)"/>
    <arg name="machine" value=""/>
    <arg name="ingest" value="false"/>
  </include>

  <node pkg="multicam_localization" type="triangulator" name="triangulator" output="screen">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
    <param name="observations_topic" value="blobs"/>
    <param name="class_name" value="head"/>
    <!-- One frame period: every camera's frame joins the group, moved to its instant (motion_compensation). -->
    <param name="window_s" value="0.1"/>
    <param name="marker_radius_m" value="$(arg marker_radius_m)"/>
  </node>

  <include file="$(find multicam_localization)/launch/localization.launch">
    <arg name="robot_config" value="$(arg robot_config)"/>
    <arg name="fixes" value="pose"/>
    <arg if="$(arg per_camera_fusion)" name="cameras" value="$(arg camera_list)"/>
    <arg if="$(arg per_camera_fusion)" name="marker_radius_m" value="$(arg marker_radius_m)"/>
    <arg name="time_offsets_file" value="$(arg time_offsets_file)"/>
    <arg name="save_time_offsets" value="$(arg save_time_offsets)"/>
    <arg name="time_offset_hold_s" value="$(arg time_offset_hold_s)"/>
  </include>

  <node if="$(arg report)" pkg="multicam_localization" type="demo_report.py" name="demo_report" output="screen">
    <param name="duration_s" value="$(arg duration_s)"/>
    <param name="output_dir" value="$(arg report_dir)"/>
    <param name="vision_topic" value="pose"/>
    <param name="fused_topic" value="localizer/pose"/>
    <param name="shutdown_when_done" value="false"/>
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
  </node>
</launch>
