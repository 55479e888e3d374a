<!-- One simulated camera: mjpeg_camera ingesting sim_lab's stream on 127.0.0.1:port (true
     intrinsics from config/sim/<camera>.yaml) and the blob detector on its images; nodelet:=true
     runs both in one manager (/<camera>/camera_manager), the JPEG handed over without a copy. -->
<launch>
  <arg name="camera"/>
  <arg name="port"/>
  <arg name="half_resolution" default="true"/>
  <arg name="nodelet" default="false"/>
  <group ns="$(arg camera)">
    <node if="$(arg nodelet)" pkg="nodelet" type="nodelet" name="camera_manager" args="manager" output="screen"/>
    <node pkg="$(eval 'nodelet' if nodelet else 'multicam_localization')" type="$(eval 'nodelet' if nodelet else 'mjpeg_camera')"
          name="mjpeg_camera" args="$(eval 'load multicam_localization/MjpegCamera camera_manager' if nodelet else '')"
          output="screen">
      <param name="url" value="http://127.0.0.1:$(arg port)/?action=stream"/>
      <param name="camera_name" value="$(arg camera)"/>
      <param name="frame_id" value="$(arg camera)_optical"/>
      <param name="camera_info_url" value="file://$(find multicam_localization)/config/sim/$(arg camera).yaml"/>
      <param name="stall_timeout_s" value="2.0"/>
    </node>
    <node pkg="$(eval 'nodelet' if nodelet else 'multicam_localization')" type="$(eval 'nodelet' if nodelet else 'blob_detector')"
          name="blob_detector" args="$(eval 'load multicam_localization/BlobDetector camera_manager' if nodelet else '')">
      <rosparam command="load" file="$(find multicam_localization)/config/blob_classes.yaml"/>
      <param name="compressed" value="$(arg half_resolution)"/>
      <param name="half_resolution" value="$(arg half_resolution)"/>
    </node>
  </group>
</launch>
