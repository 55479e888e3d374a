<!-- One simulated camera: mjpeg_camera ingesting sim_lab's stream on 127.0.0.1:port (true
     intrinsics from config/sim/<camera>.yaml) and the blob detector on its images. -->
<launch>
  <arg name="camera"/>
  <arg name="port"/>
  <arg name="half_resolution" default="true"/>
  <group ns="$(arg camera)">
    <node pkg="multicam_localization" type="mjpeg_camera" name="mjpeg_camera" output="screen">
      <param name="url" value="http://127.0.0.1:$(arg port)/?action=stream"/>
      <param name="camera_name" value="$(arg camera)"/>
      <param name="frame_id" value="$(arg camera)_optical"/>
      <param name="camera_info_url" value="file://$(find multicam_localization)/config/sim/$(arg camera).yaml"/>
      <param name="stall_timeout_s" value="2.0"/>
    </node>
    <node pkg="multicam_localization" type="blob_detector" name="blob_detector">
      <rosparam command="load" file="$(find multicam_localization)/config/blob_classes.yaml"/>
      <param name="compressed" value="$(arg half_resolution)"/>
      <param name="half_resolution" value="$(arg half_resolution)"/>
    </node>
  </group>
</launch>
