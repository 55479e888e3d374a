<!-- One simulated camera: lab_camera.launch's pipeline (mjpeg_camera + blob detector, nodelet:=true
     in one manager), its mjpeg_camera ingesting sim_lab's stream on 127.0.0.1:port with the true
     intrinsics from config/sim/<camera>.yaml. -->
<launch>
  <arg name="camera"/>
  <arg name="port"/>
  <arg name="half_resolution" default="true"/>
  <arg name="nodelet" default="false"/>
  <arg name="rolling_shutter_readout_s" default="0.0" doc="the camera's row readout time (s): each blob is stamped with its row's exposure"/>
  <arg name="track_class" default=""/>
  <group ns="$(arg camera)">
    <param name="mjpeg_camera/url" value="http://127.0.0.1:$(arg port)/?action=stream"/>
    <param name="mjpeg_camera/camera_name" value="$(arg camera)"/>
    <param name="mjpeg_camera/frame_id" value="$(arg camera)_optical"/>
    <param name="blob_detector/rolling_shutter_readout_s" value="$(arg rolling_shutter_readout_s)"/>
    <param name="mjpeg_camera/camera_info_url" value="file://$(find multicam_localization)/config/sim/$(arg camera).yaml"/>
    <param name="mjpeg_camera/stall_timeout_s" value="2.0"/>
  </group>
  <include file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="machine" value=""/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
    <arg name="respawn" value="false"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>
</launch>
