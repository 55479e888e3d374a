<!-- The localization graph for a real lab, from config/:
       cameras.yaml             per camera: camera_name, url, camera_info_url (launch/cameras.launch)
       reference_points.yaml    the numbered reference points (coordinates or a distance matrix)
       robot.yaml               wheel radius, axle, ticks per revolution, inversion, marker height
     roslaunch multicam_localization lab.launch [ingest:=false] [fusion:=false] ...
     Distributed: set camera_host:=<host> (and camera_host_user / env loader) to run ingest and
     detection on the camera side and the rest here; see README "Several machines". -->
<launch>
  <arg name="cameras" default="$(find multicam_localization)/config/cameras.yaml"/>
  <arg name="reference_points" default="$(find multicam_localization)/config/reference_points.yaml"/>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="extrinsics_file" default="$(find multicam_localization)/config/extrinsics.yaml"/>
  <arg name="ingest" default="true" doc="start the mjpeg_camera nodes"/>
  <arg name="detect" default="true" doc="start the blob detectors"/>
  <arg name="calibrate" default="true" doc="start the extrinsic calibrator (call ~calibrate when ready)"/>
  <arg name="triangulate" default="true"/>
  <arg name="fusion" default="true" doc="start wheel_odometry + localizer"/>
  <arg name="half_resolution" default="true"/>
  <arg name="marker_height_m" default="1.65"/>
  <!-- Machines: everything runs on localhost unless camera_host is set. -->
  <arg name="camera_host" default="localhost"/>
  <arg name="camera_host_user" default="$(optenv USER)" doc="login on camera_host (needed only when camera_host is set)"/>
  <arg name="camera_host_env_loader" default="/opt/multicam_localization/env.sh"/>
  <machine name="central" address="localhost" default="true"/>
  <machine if="$(eval camera_host != 'localhost')" name="camera_host" address="$(arg camera_host)"
           user="$(arg camera_host_user)" env-loader="$(arg camera_host_env_loader)"/>
  <arg name="camera_machine" value="$(eval 'central' if camera_host == 'localhost' else 'camera_host')"/>

  <rosparam if="$(arg ingest)" command="load" file="$(arg cameras)"/>
  <include file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="cam1"/> <arg name="machine" value="$(arg camera_machine)"/>
    <arg name="ingest" value="$(arg ingest)"/> <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
  </include>
  <include file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="cam2"/> <arg name="machine" value="$(arg camera_machine)"/>
    <arg name="ingest" value="$(arg ingest)"/> <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
  </include>
  <include file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="cam3"/> <arg name="machine" value="$(arg camera_machine)"/>
    <arg name="ingest" value="$(arg ingest)"/> <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
  </include>
  <include file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="cam4"/> <arg name="machine" value="$(arg camera_machine)"/>
    <arg name="ingest" value="$(arg ingest)"/> <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
  </include>

  <node pkg="multicam_localization" type="static_transform_publisher" name="marker_tf"
        args="0 0 $(arg marker_height_m) 0 0 0 base_link marker"/>

  <!-- LAB_EXTRINSICS -->

  <node if="$(arg triangulate)" pkg="multicam_localization" type="triangulator" name="triangulator" output="screen">
    <rosparam param="cameras">[cam1, cam2, cam3, cam4]</rosparam>
    <param name="observations_topic" value="blobs"/>
    <param name="class_name" value="head"/>
  </node>

  <include if="$(arg fusion)" file="$(find multicam_localization)/launch/localization.launch">
    <arg name="robot_config" value="$(arg robot_config)"/>
    <arg name="fixes" value="pose"/>
  </include>

  <node pkg="multicam_localization" type="camera_frusta.py" name="camera_frusta">
    <rosparam param="cameras">[cam1, cam2, cam3, cam4]</rosparam>
  </node>
</launch>
