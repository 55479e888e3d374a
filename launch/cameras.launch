<launch>
  <!-- One mjpeg_camera per lab camera (ingest only; lab.launch adds detection and the rest).
       config/cameras.yaml holds, per camera namespace, the node's private parameters (camera_name,
       url, camera_info_url, ...): copy it, edit the URLs and pass cameras:=/path/to/your.yaml.
       A fifth camera: a block in the YAML and its name in camera_names (NAME@HOST runs it on HOST). -->
  <arg name="cameras" default="$(find multicam_localization)/config/cameras.yaml"/>
  <arg name="camera_names" default="cam1 cam2 cam3 cam4"/>
  <machine name="central" address="localhost" default="true"/>
  <rosparam command="load" file="$(arg cameras)"/>
  <include file="$(find multicam_localization)/launch/lab_cameras.launch">
    <arg name="camera_names" value="$(arg camera_names)"/>
    <arg name="detect" value="false"/>
  </include>
</launch>
