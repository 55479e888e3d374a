<!-- The whole job on the simulated lab, no hardware (what `make demo` runs, headless):
     sim_lab serves 4 MJPEG cameras (num_cameras, up to 8) on 127.0.0.1 -> an mjpeg_camera node each -> blob detectors ->
     extrinsic calibration from the reference points at start-up -> triangulator ->
     wheel_odometry + localizer -> tf map -> cameras, map -> odom -> base_link -> marker;
     the robot's forward stereo pair -> stereo_avoidance; demo_report writes demo-report/.
     roslaunch multicam_localization sim_lab.launch [duration_s:=60] [report_dir:=...] [rviz:=true]
       [timing:=free-running|synchronized] [appearance:=clean|lab] [speed_mps:=0.16] [blind_all_but:=cam1 blind_from_s:=20 blind_until_s:=26]
       [num_cameras:=6] -->
<launch>
  <arg name="duration_s" default="60" doc="simulated seconds before the report is written and the demo ends"/>
  <arg name="report_dir" default="$(env HOME)/multicam_localization_demo-report"/>
  <arg name="report" default="true"/>
  <arg name="fps" default="10" doc="MJPEG frame rate of every camera (the lab's 10 fps)"/>
  <arg name="base_port" default="18181" doc="cam1 streams on base_port, cam2 on base_port + 1, ..."/>
  <arg name="half_resolution" default="true" doc="blob detection on a half-resolution decode"/>
  <arg name="camera_nodelets" default="false" doc="each camera's ingest and detector as nodelets in one manager (zero-copy JPEG hand-off)"/>
  <arg name="stereo" default="true"/>
  <arg name="rviz" default="false"/>
  <arg name="robot_config" default="$(find multicam_localization)/config/robot.yaml"/>
  <arg name="num_cameras" default="4" doc="cameras in the simulated lab, 1..8: cam1..cam4 in the corners, cam5..cam8 (wide lenses) in the middles of the walls"/>
  <arg name="camera_names" value="$(eval ' '.join('cam1 cam2 cam3 cam4 cam5 cam6 cam7 cam8'.split()[:int(num_cameras)]))"/>
  <arg name="camera_list" value="$(eval str(arg('camera_names').split()))"/>
  <!-- The 4-camera lab's file, or one per camera count (a 6-camera run leaves the default one alone). -->
  <arg name="extrinsics_file" default="$(eval env('HOME') + '/.ros/multicam_localization_sim' + ('' if int(num_cameras) == 4 else str(num_cameras)) + '_extrinsics.yaml')"/>
  <!-- Beside the extrinsics (as lab.launch keeps them): a test that puts its extrinsics in /tmp
       then keeps its offsets there too, not in the demo's ~/.ros file. -->
  <arg name="time_offsets_file" default="$(eval arg('extrinsics_file').rsplit('.', 1)[0] + '_time_offsets.yaml')" doc="the localizer's per-camera time offsets (read at start, saved every 10 s)"/>
  <arg name="drop_camera" default="" doc="this camera goes offline at drop_after_s (tests: localization with the others)"/>
  <arg name="drop_after_s" default="0"/>
  <arg name="timing" default="free-running" doc="camera timing: free-running (own clocks, latency, drops) or synchronized (exact stamps)"/>
  <arg name="appearance" default="clean" doc="clean: one steady light, identical global-shutter cameras; lab: exposure, light step, distractors, people, rolling shutter (docs/lab-appearance.md)"/>
  <!-- The lab preset's cameras read their rows out over 30 ms (mcl::sim lab preset, a Pi camera):
       the detectors stamp each observation with its row's exposure, as on a real rolling-shutter camera. -->
  <arg name="rolling_shutter_readout_s" default="$(eval 0.03 if appearance == 'lab' else 0.0)" doc="the detectors' rolling_shutter_readout_s (s)"/>
  <!-- The lab preset switches a light: the marker's class follows it through the localizer's answers. -->
  <arg name="track_class" default="$(eval 'head' if appearance == 'lab' else '')" doc="the blob detectors' ~track_class ('': fixed classes)"/>
  <arg name="speed_mps" default="0.16" doc="top speed of the robot's scripted loop, (0, 1] m/s"/>
  <arg name="estimate_wheel_scale" default="true" doc="the localizer estimates each wheel's scale error"/>
  <arg name="blind_all_but" default="" doc="one-camera stretch: only this camera sees the robot from blind_from_s to blind_until_s"/>
  <arg name="blind_from_s" default="20"/>
  <arg name="blind_until_s" default="26"/>

  <node pkg="multicam_localization" type="sim_lab" name="sim_lab" output="screen" required="true">
    <rosparam command="load" file="$(find multicam_localization)/config/sim_lab.yaml"/>
    <param name="num_cameras" value="$(arg num_cameras)"/>
    <param name="robot_config" value="$(arg robot_config)"/>
    <param name="fps" value="$(arg fps)"/>
    <param name="base_port" value="$(arg base_port)"/>
    <param name="drop_camera" value="$(arg drop_camera)"/>
    <param name="drop_after_s" value="$(arg drop_after_s)"/>
    <param name="stereo" value="$(arg stereo)"/>
    <param name="timing" value="$(arg timing)"/>
    <param name="appearance" value="$(arg appearance)"/>
    <param name="speed_mps" value="$(arg speed_mps)"/>
    <param name="blind_all_but" value="$(arg blind_all_but)"/>
    <param name="blind_from_s" value="$(arg blind_from_s)"/>
    <param name="blind_until_s" value="$(arg blind_until_s)"/>
  </node>
  <!-- The robot's forward stereo pair (sim_lab ~stereo) -> stereo_avoidance in /stereo. -->
  <include if="$(arg stereo)" file="$(find multicam_localization)/launch/sim_stereo.launch"/>

  <!-- One camera pipeline per simulated camera: ingest + colour blobs. -->
  <include file="$(find multicam_localization)/launch/sim_cameras.launch">
    <arg name="camera_names" value="$(arg camera_names)"/>
    <arg name="port" value="$(arg base_port)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg camera_nodelets)"/>
    <arg name="rolling_shutter_readout_s" value="$(arg rolling_shutter_readout_s)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>

  <!-- base_link -> marker: the head the cameras see (config/robot.yaml marker_height_m). -->
  <node pkg="multicam_localization" type="static_transform_publisher" name="marker_tf"
        args="0 0 1.65 0 0 0 base_link marker"/>

  <!-- Extrinsic calibration from the reference points, called automatically once the cameras
       stream (calibrate_on_start checks the answer); publishes tf_static map -> <camera>_optical. -->
  <node pkg="multicam_localization" type="extrinsic_calibrator" name="extrinsic_calibrator" output="screen">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
    <param name="reference_points_file" value="$(find multicam_localization)/config/sim/reference_points.yaml"/>
    <param name="extrinsics_file" value="$(arg extrinsics_file)"/>
    <param name="max_rms_px" value="2.0"/>
  </node>
  <node pkg="multicam_localization" type="calibrate_on_start.py" name="calibrate_on_start" output="screen"/>

  <node pkg="multicam_localization" type="triangulator" name="triangulator" output="screen">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
    <param name="observations_topic" value="blobs"/>
    <param name="class_name" value="head"/>
    <!-- One frame period: every camera's frame joins the group, moved to its instant (motion_compensation). -->
    <param name="window_s" value="0.1"/>
    <!-- marker_radius_m (the sphere correction) from robot.yaml, the sim's robot too. -->
    <rosparam command="load" file="$(arg robot_config)"/>
  </node>

  <!-- The localizer uses every camera's blobs at their own stamps (the cameras run free); the
       triangulator's fixes stay the vision-only output the report compares with. -->
  <include file="$(find multicam_localization)/launch/localization.launch">
    <arg name="robot_config" value="$(arg robot_config)"/>
    <arg name="fixes" value="pose"/>
    <arg name="cameras" value="$(arg camera_list)"/>
    <arg name="time_offsets_file" value="$(arg time_offsets_file)"/>
    <arg name="estimate_wheel_scale" value="$(arg estimate_wheel_scale)"/>
  </include>


  <node pkg="multicam_localization" type="camera_frusta.py" name="camera_frusta">
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
  </node>

  <node if="$(arg report)" pkg="multicam_localization" type="demo_report.py" name="demo_report" output="screen"
        required="true">
    <param name="duration_s" value="$(arg duration_s)"/>
    <param name="output_dir" value="$(arg report_dir)"/>
    <param name="vision_topic" value="pose"/>
    <param name="fused_topic" value="localizer/pose"/>
    <param name="blind_all_but" value="$(arg blind_all_but)"/>
    <param name="blind_from_s" value="$(arg blind_from_s)"/>
    <param name="blind_until_s" value="$(arg blind_until_s)"/>
    <rosparam param="cameras" subst_value="true">$(arg camera_list)</rosparam>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find multicam_localization)/config/lab.rviz"/>
</launch>
