<!-- One lab camera: mjpeg_camera (its parameters loaded from cameras.yaml into
     /<camera>/mjpeg_camera/) and the blob detector, on the given machine. -->
<launch>
  <arg name="camera"/>
  <arg name="machine" default="central"/>
  <arg name="ingest" default="true"/>
  <arg name="detect" default="true"/>
  <arg name="half_resolution" default="true"/>
  <group ns="$(arg camera)">
    <node if="$(arg ingest)" machine="$(arg machine)" pkg="multicam_localization" type="mjpeg_camera"
          name="mjpeg_camera" output="screen" respawn="true"/>
    <node if="$(arg detect)" machine="$(arg machine)" pkg="multicam_localization" type="blob_detector"
          name="blob_detector">
      <rosparam command="load" file="$(find multicam_localization)/config/blob_classes.yaml"/>
      <param name="compressed" value="$(arg half_resolution)"/>
      <param name="half_resolution" value="$(arg half_resolution)"/>
    </node>
  </group>
</launch>
