<launch>
  <!-- One mjpeg_camera per lab camera. config/cameras.yaml holds, per camera namespace, the node's
       private parameters (camera_name, url, camera_info_url, ...): copy it, edit the URLs and pass
       cameras:=/path/to/your.yaml. Add a <group> here for a fifth camera. -->
  <arg name="cameras" default="$(find multicam_localization)/config/cameras.yaml"/>
  <rosparam command="load" file="$(arg cameras)"/>

  <group ns="cam1">
    <node pkg="multicam_localization" type="mjpeg_camera" name="mjpeg_camera" output="screen" respawn="true"/>
  </group>
  <group ns="cam2">
    <node pkg="multicam_localization" type="mjpeg_camera" name="mjpeg_camera" output="screen" respawn="true"/>
  </group>
  <group ns="cam3">
    <node pkg="multicam_localization" type="mjpeg_camera" name="mjpeg_camera" output="screen" respawn="true"/>
  </group>
  <group ns="cam4">
    <node pkg="multicam_localization" type="mjpeg_camera" name="mjpeg_camera" output="screen" respawn="true"/>
  </group>
</launch>
