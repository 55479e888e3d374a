<!-- One camera: mjpeg_camera (its private parameters under /<camera>/mjpeg_camera/: from
     cameras.yaml in the lab, set by sim_camera.launch in the sim) and the blob detector, on the
     given machine. With nodelet:=true both run as nodelets in one manager
     (/<camera>/camera_manager): the JPEG goes from the camera to the detector as a shared pointer,
     never serialized or copied (bench/camera_path_nodelets.py). -->
<launch>
  <arg name="camera"/>
  <arg name="machine" default="central"/>
  <arg name="ingest" default="true"/>
  <arg name="detect" default="true"/>
  <arg name="half_resolution" default="true"/>
  <arg name="nodelet" default="false"/>
  <arg name="respawn" default="true" doc="restart the camera node (and with nodelets every part) when it dies"/>
  <arg name="track_class" default="" doc="blob_detector ~track_class: this colour class follows the light through the localizer's marker_accepted answers ('': fixed classes)"/>
  <group ns="$(arg camera)">
    <node if="$(arg nodelet)" machine="$(arg machine)" pkg="nodelet" type="nodelet" name="camera_manager"
          args="manager" output="screen" respawn="$(arg respawn)"/>
    <node if="$(arg ingest)" machine="$(arg machine)" pkg="$(eval 'nodelet' if nodelet else 'multicam_localization')"
          type="$(eval 'nodelet' if nodelet else 'mjpeg_camera')" name="mjpeg_camera" output="screen"
          respawn="$(arg respawn)" args="$(eval 'load multicam_localization/MjpegCamera camera_manager' if nodelet else '')"/>
    <node if="$(arg detect)" machine="$(arg machine)" pkg="$(eval 'nodelet' if nodelet else 'multicam_localization')"
          type="$(eval 'nodelet' if nodelet else 'blob_detector')" name="blob_detector"
          respawn="$(eval nodelet and respawn)"
          args="$(eval 'load multicam_localization/BlobDetector camera_manager' if nodelet else '')">
      <rosparam command="load" file="$(find multicam_localization)/config/blob_classes.yaml"/>
      <param name="compressed" value="$(arg half_resolution)"/>
      <param name="half_resolution" value="$(arg half_resolution)"/>
      <param name="track_class" value="$(arg track_class)"/>
    </node>
  </group>
</launch>
