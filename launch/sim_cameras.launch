<!-- Every simulated camera of camera_names (space-separated): sim_camera.launch for the first,
     on 127.0.0.1:port, then this file again for the rest on port + 1, ... (roslaunch has no loop). -->
<launch>
  <arg name="camera_names"/>
  <arg name="port"/>
  <arg name="half_resolution" default="true"/>
  <arg name="nodelet" default="false" doc="each camera's ingest and detector as nodelets in one manager"/>
  <arg name="rolling_shutter_readout_s" default="0.0"/>
  <arg name="track_class" default=""/>
  <arg name="first" value="$(eval (arg('camera_names').split() + [''])[0])"/>
  <arg name="rest" value="$(eval ' '.join(arg('camera_names').split()[1:]))"/>
  <include if="$(eval first != '')" file="$(find multicam_localization)/launch/sim_camera.launch">
    <arg name="camera" value="$(arg first)"/>
    <arg name="port" value="$(arg port)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
    <arg name="rolling_shutter_readout_s" value="$(arg rolling_shutter_readout_s)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>
  <include if="$(eval rest != '')" file="$(find multicam_localization)/launch/sim_cameras.launch">
    <arg name="camera_names" value="$(arg rest)"/>
    <arg name="port" value="$(eval int(port) + 1)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
    <arg name="rolling_shutter_readout_s" value="$(arg rolling_shutter_readout_s)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>
</launch>
