<launch>
  <!-- The three detectors of one camera, in the camera's namespace (its image_raw[/compressed]).
       roslaunch multicam_localization detectors.launch camera:=cam1 [compressed:=true] [tag_size_m:=0.16] -->
  <arg name="camera" default="cam1"/>
  <arg name="compressed" default="false"/>
  <arg name="half_resolution" default="false"/>
  <arg name="tag_size_m" default="0.0"/>
  <arg name="classes" default="$(find multicam_localization)/config/blob_classes.yaml"/>
  <group ns="$(arg camera)">
    <node pkg="multicam_localization" type="blob_detector" name="blob_detector">
      <rosparam command="load" file="$(arg classes)"/>
      <param name="compressed" value="$(arg compressed)"/>
      <param name="half_resolution" value="$(arg half_resolution)"/>
    </node>
    <node pkg="multicam_localization" type="checkerboard_detector" name="checkerboard_detector">
      <param name="compressed" value="$(arg compressed)"/>
    </node>
    <node pkg="multicam_localization" type="apriltag_detector" name="apriltag_detector">
      <param name="compressed" value="$(arg compressed)"/>
      <param name="tag_size_m" value="$(arg tag_size_m)"/>
    </node>
  </group>
</launch>
