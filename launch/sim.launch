<!-- The simulated lab alone: 4 MJPEG cameras on 127.0.0.1, wheel_ticks, ground truth, truth/ tf. -->
<launch>
  <arg name="camera_info_dir" default="$(env HOME)/.ros/sim_lab_camera_info"/>
  <node pkg="multicam_localization" type="sim_lab" name="sim_lab" output="screen">
    <rosparam command="load" file="$(find multicam_localization)/config/sim_lab.yaml"/>
    <param name="camera_info_dir" value="$(arg camera_info_dir)"/>
  </node>
</launch>
