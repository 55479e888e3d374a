<!-- Stereo obstacle avoidance on opencv-doc's aloe pair: stereo_pair_publisher plays the pair as a
     stereo camera would (half size by default, 641x555), stereo_avoidance computes disparity and the
     escape direction. With a real rig, drop the publisher and remap left/right to your driver's topics.
       roslaunch multicam_localization stereo_avoidance.launch [nodelet:=true] [scale:=0.5] -->
<launch>
  <arg name="ns" default="stereo"/>
  <arg name="scale" default="0.5"/>
  <arg name="rate_hz" default="5"/>
  <arg name="nodelet" default="false"/>
  <arg name="data_dir" default="/usr/share/doc/opencv-doc/examples/data"/>
  <arg name="num_disparities" default="112"/>
  <arg name="threat_distance_m" default="6.0"/>

  <group ns="$(arg ns)">
    <node pkg="multicam_localization" type="stereo_pair_publisher" name="stereo_pair_publisher" required="true">
      <param name="left_image" value="$(arg data_dir)/aloeL.jpg"/>
      <param name="right_image" value="$(arg data_dir)/aloeR.jpg"/>
      <param name="stereo_calibration" value="$(find multicam_localization)/config/stereo_aloe.yaml"/>
      <param name="scale" value="$(arg scale)"/>
      <param name="rate_hz" value="$(arg rate_hz)"/>
    </node>

    <node unless="$(arg nodelet)" pkg="multicam_localization" type="stereo_avoidance" name="stereo_avoidance" output="screen">
      <param name="num_disparities" value="$(arg num_disparities)"/>
      <param name="threat_distance_m" value="$(arg threat_distance_m)"/>
      <param name="approximate_sync_slop_s" value="0.01"/>
    </node>

    <group if="$(arg nodelet)">
      <node pkg="nodelet" type="nodelet" name="stereo_manager" args="manager" output="screen"/>
      <node pkg="nodelet" type="nodelet" name="stereo_avoidance" args="load multicam_localization/StereoAvoidance stereo_manager" output="screen">
        <param name="num_disparities" value="$(arg num_disparities)"/>
        <param name="threat_distance_m" value="$(arg threat_distance_m)"/>
        <param name="approximate_sync_slop_s" value="0.01"/>
      </node>
    </group>
  </group>
</launch>
