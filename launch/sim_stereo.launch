<!-- Stereo obstacle avoidance on the simulated robot's forward stereo pair (sim_lab publishes
     stereo/left|right/image_raw + camera_info, 640x480, 10 cm baseline, and tf base_link ->
     stereo_left_optical). Included by sim_lab.launch; needs a running sim_lab (or any stereo driver
     publishing <ns>/left|right/image_raw + camera_info).
       roslaunch multicam_localization sim_stereo.launch [threat_distance_m:=1.5] [ground_frame:=base_link] -->
<launch>
  <arg name="ns" default="stereo" doc="namespace of the stereo pair's topics (sim_lab's ~stereo_ns)"/>
  <arg name="threat_distance_m" default="1.5" doc="obstacles nearer than this raise the threat flag (the demo path passes the first box at ~1.3 m)"/>
  <arg name="num_disparities" default="96" doc="disparity range: 96 px reaches 0.54 m (fx 520 px x 0.10 m / 96)"/>
  <arg name="ground_frame" default="base_link" doc="z = 0 of this frame is the floor, not an obstacle; empty: off"/>
  <arg name="min_obstacle_height_m" default="0.05"/>
  <arg name="nodelet" default="false"/>

  <group ns="$(arg ns)">
    <node unless="$(arg nodelet)" pkg="multicam_localization" type="stereo_avoidance" name="stereo_avoidance" output="screen">
      <param name="num_disparities" value="$(arg num_disparities)"/>
      <param name="threat_distance_m" value="$(arg threat_distance_m)"/>
      <param name="ground_frame" value="$(arg ground_frame)"/>
      <param name="min_obstacle_height_m" value="$(arg min_obstacle_height_m)"/>
      <param name="approximate_sync_slop_s" value="0.01"/>
    </node>
    <group if="$(arg nodelet)">
      <node pkg="nodelet" type="nodelet" name="stereo_manager" args="manager" output="screen"/>
      <node pkg="nodelet" type="nodelet" name="stereo_avoidance" args="load multicam_localization/StereoAvoidance stereo_manager" output="screen">
        <param name="num_disparities" value="$(arg num_disparities)"/>
        <param name="threat_distance_m" value="$(arg threat_distance_m)"/>
        <param name="ground_frame" value="$(arg ground_frame)"/>
        <param name="min_obstacle_height_m" value="$(arg min_obstacle_height_m)"/>
        <param name="approximate_sync_slop_s" value="0.01"/>
      </node>
    </group>
  </group>
</launch>
