<!-- The localization graph for a real lab, from config/ (docs/first-real-lab.md walks through it):
       cameras.yaml             per camera: camera_name, url, camera_info_url (one block per camera)
       reference_points.yaml    the numbered reference points (coordinates or a distance matrix),
                                optionally a floor board and AprilTags
       robot.yaml               wheels, encoders, marker_height_m, marker_radius_m (the only place)
     roslaunch multicam_localization lab.launch [cameras:=my_cameras.yaml] [fusion:=false] ...
     then calibrate the extrinsics once:
       rosservice call /extrinsic_calibrator/calibrate "{}"
     or start with calibrate_on_start:=true. The result is saved to extrinsics_file and published
     again at every later start.
     Distributed: set camera_host:=<host> (and camera_host_user / env loader) to run every camera's
     ingest and detection on one camera-side host, or name a host per camera in camera_names
     (NAME@HOST); the rest runs here. See docs/lab-setup.md "Several machines". -->
<launch>
  <arg name="cameras" default="$(find multicam_localization)/config/cameras.yaml"/>
  <!-- The one list of the lab's cameras (space-separated, any number), as named in cameras.yaml.
       NAME@HOST runs that camera's ingest and detection on HOST (login camera_host_user, env-loader
       camera_host_env_loader), e.g. "cam1 cam2 cam3@pi-east cam4@pi-east cam5@pi-west". -->
  <arg name="camera_names" default="cam1 cam2 cam3 cam4"/>
  <arg name="per_camera_fusion" default="true" doc="the localizer takes each camera's blobs at their own stamps (false: the triangulator's fixes)"/>
  <arg name="reference_points" default="$(find multicam_localization)/config/reference_points.yaml"/>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="extrinsics_file" default="$(find multicam_localization)/config/extrinsics.yaml"
       doc="where ~calibrate saves map -> camera (and the calibrator loads it from at start)"/>
  <arg name="time_offsets_file" default="$(eval arg('extrinsics_file').rsplit('.', 1)[0] + '_time_offsets.yaml')" doc="the localizer's per-camera time offsets (read at start, saved every 10 s)"/>
  <arg name="ingest" default="true" doc="start the mjpeg_camera nodes"/>
  <arg name="detect" default="true" doc="start the blob detectors"/>
  <arg name="calibrate" default="true" doc="start the extrinsic calibrator (call ~calibrate when ready)"/>
  <arg name="calibrate_on_start" default="false" doc="call ~calibrate automatically once the cameras stream"/>
  <arg name="method" default="all" doc="extrinsic method: points, board, tags or all"/>
  <arg name="max_rms_px" default="2.0" doc="a camera reprojecting worse than this is refused"/>
  <arg name="triangulate" default="true"/>
  <arg name="fusion" default="true" doc="start wheel_odometry + localizer"/>
  <arg name="half_resolution" default="true"/>
  <arg name="camera_nodelets" default="false" doc="each camera's ingest and detector as nodelets in one manager (zero-copy JPEG hand-off)"/>
  <arg name="track_class" default="" doc="blob_detector ~track_class: the marker's colour class follows the light through the localizer's answers (e.g. head; '': fixed classes)"/>
  <!-- Machines: everything runs on localhost unless camera_host is set. -->
  <arg name="camera_host" default="localhost"/>
  <arg name="camera_host_user" default="$(optenv USER root)" doc="login on camera_host (needed only when camera_host is set)"/>
  <arg name="camera_host_env_loader" default="/opt/multicam_localization/env.sh"/>
  <machine name="central" address="localhost" default="true"/>
  <machine if="$(eval camera_host != 'localhost')" name="camera_host" address="$(arg camera_host)"
           user="$(arg camera_host_user)" env-loader="$(arg camera_host_env_loader)"/>
  <arg name="camera_machine" value="$(eval 'central' if camera_host == 'localhost' else 'camera_host')"/>
  <!-- camera_names as a YAML list for the nodes' ~cameras (the names, without @HOST). -->
  <arg name="camera_list" value="$(eval str([entry.split('@')[0] for entry in arg('camera_names').split()]))"/>

  <rosparam if="$(arg ingest)" command="load" file="$(arg cameras)"/>
  <include if="$(eval arg('camera_names').split() != [])" file="$(find multicam_localization)/launch/lab_cameras.launch">
    <arg name="camera_names" value="$(arg camera_names)"/> <arg name="machine" value="$(arg camera_machine)"/>
    <arg name="host_user" value="$(arg camera_host_user)"/> <arg name="host_env_loader" value="$(arg camera_host_env_loader)"/>
    <arg name="ingest" value="$(arg ingest)"/> <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/> <arg name="nodelet" value="$(arg camera_nodelets)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>

  <!-- base_link -> marker from robot.yaml (marker_height_m, marker_offset_x_m / _y_m). -->
  <node pkg="multicam_localization" type="static_transform_publisher" name="marker_tf" args="base_link marker">
    <param name="robot_config" value="$(arg robot_config)"/>
  </node>

  <!-- map -> <camera>_optical: published from extrinsics_file at start when it exists, replaced by
       every successful ~calibrate. -->
  <group if="$(arg calibrate)">
    <node pkg="multicam_localization" type="extrinsic_calibrator" name="extrinsic_calibrator" output="screen">
      <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
      <param name="reference_points_file" value="$(arg reference_points)"/>
      <param name="extrinsics_file" value="$(arg extrinsics_file)"/>
      <param name="method" value="$(arg method)"/>
      <param name="max_rms_px" value="$(arg max_rms_px)"/>
    </node>
    <node if="$(arg calibrate_on_start)" pkg="multicam_localization" type="calibrate_on_start.py"
          name="calibrate_on_start" output="screen">
      <param name="max_rms_px" value="$(arg max_rms_px)"/>
    </node>
  </group>

  <node if="$(arg triangulate)" pkg="multicam_localization" type="triangulator" name="triangulator" output="screen">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
    <param name="observations_topic" value="blobs"/>
    <param name="class_name" value="head"/>
    <!-- marker_radius_m (the triangulator's sphere correction) from robot.yaml; its other keys are unused here. -->
    <rosparam command="load" file="$(arg robot_config)"/>
    <!-- One frame period: every camera's frame joins a group and is moved to its instant
         (motion_compensation), stamps corrected by the localizer's saved offsets. -->
    <param name="window_s" value="0.1"/>
    <param name="time_offsets_file" value="$(arg time_offsets_file)"/>
  </node>

  <!-- The localizer uses every camera's blobs at their own stamps (cameras on their own clocks),
       with each camera's time offset estimated and saved beside the extrinsics;
       per_camera_fusion:=false fuses the triangulator's fixes instead (hardware-triggered rigs). -->
  <include if="$(arg fusion)" file="$(find multicam_localization)/launch/localization.launch">
    <arg name="robot_config" value="$(arg robot_config)"/>
    <arg name="fixes" value="pose"/>
    <arg if="$(arg per_camera_fusion)" name="cameras" value="$(arg camera_list)"/>
    <arg name="time_offsets_file" value="$(arg time_offsets_file)"/>
  </include>

  <node pkg="multicam_localization" type="camera_frusta.py" name="camera_frusta">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
  </node>
</launch>
