<!-- `make record-demo`: the simulated lab (sim_lab.launch, no report) recorded to a bag that
     replay.launch plays back: cameras' image_raw/compressed + camera_info, wheel_ticks, /tf_static
     (the calibrated cameras, base_link -> marker, the sim's truth frames) and the ground truth.
       roslaunch multicam_localization record_demo.launch output:=/path/run.bag [duration_s:=30] [fps:=10] [timing:=synchronized] -->
<launch>
  <arg name="output" default="$(env HOME)/multicam_localization_demo.bag"/>
  <arg name="duration_s" default="30"/>
  <arg name="fps" default="10"/>
  <arg name="base_port" default="18181"/>
  <arg name="extrinsics_file" default="/tmp/multicam_localization_record_demo_extrinsics.yaml"/>
  <!-- test/data/sim_replay_free_running.bag is recorded free-running (replay.test, replay_shifted_camera.test);
       test/data/sim_replay.bag synchronized (the rosbag source of test_cmd_calibrate_rig). -->
  <arg name="timing" default="free-running" doc="sim_lab camera timing: free-running or synchronized"/>
  <include file="$(find multicam_localization)/launch/sim_lab.launch">
    <arg name="report" value="false"/>
    <arg name="fps" value="$(arg fps)"/>
    <arg name="base_port" value="$(arg base_port)"/>
    <arg name="extrinsics_file" value="$(arg extrinsics_file)"/>
    <arg name="timing" value="$(arg timing)"/>
  </include>
  <node pkg="multicam_localization" type="record_demo.py" name="record_demo" output="screen" required="true">
    <param name="output" value="$(arg output)"/>
    <param name="duration_s" value="$(arg duration_s)"/>
  </node>
</launch>
