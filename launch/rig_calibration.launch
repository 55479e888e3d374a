<launch>
  <!-- Rig calibration from a waved board (ChArUco, AprilGrid or chessboard), all cameras at once:
       the extrinsic_calibrator's ~calibrate_rig service. With the cameras streaming (lab.launch or
       sim_lab.launch with waved_board set), call
         rosservice call /extrinsic_calibrator/calibrate_rig "command: 'start'"
       wave the board through the room for a minute (watch /extrinsic_calibrator/progress: views per
       camera, pairs linked, coverage), then
         rosservice call /extrinsic_calibrator/calibrate_rig "command: 'stop'"
       The rig is solved, anchored to map by the reference points / floor targets seen by
       anchor_camera (give it a view of them without the board in front), saved to extrinsics_file
       (previous kept as .bak) and published on tf_static. See docs/rig-calibration.md. -->
  <arg name="cameras" default="[cam1, cam2, cam3, cam4]"/>
  <arg name="target" default="charuco:7x5:0.1:0.075:DICT_4X4_250" doc="calib target spec (docs/rig-calibration.md)"/>
  <arg name="reference_points_file" default="$(find multicam_localization)/config/reference_points.yaml"/>
  <arg name="extrinsics_file" default="$(find multicam_localization)/config/extrinsics.yaml"/>
  <arg name="anchor_camera" default="cam1"/>
  <arg name="anchor" default="true"/>
  <arg name="sync_window_s" default="0.02" doc="frames of different cameras within this are one board instant"/>
  <arg name="calibrate_intrinsics" default="false" doc="refine each camera_info in the bundle adjustment"/>

  <node pkg="multicam_localization" type="extrinsic_calibrator" name="extrinsic_calibrator" output="screen">
    <rosparam param="cameras" subst_value="true">$(arg cameras)</rosparam>
    <param name="reference_points_file" value="$(arg reference_points_file)"/>
    <param name="extrinsics_file" value="$(arg extrinsics_file)"/>
    <param name="rig_target" value="$(arg target)"/>
    <param name="rig_anchor" value="$(arg anchor)"/>
    <param name="rig_anchor_camera" value="$(arg anchor_camera)"/>
    <param name="rig_sync_window_s" value="$(arg sync_window_s)"/>
    <param name="rig_calibrate_intrinsics" value="$(arg calibrate_intrinsics)"/>
  </node>
</launch>
