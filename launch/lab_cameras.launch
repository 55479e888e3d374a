<!-- Every camera of camera_names (space-separated, any number): lab_camera.launch for the first,
     then this file again for the rest (roslaunch has no loop; each level takes one name).
     An entry NAME@HOST runs that camera's ingest and detection on HOST (a <machine> named HOST,
     address HOST, login host_user, env-loader host_env_loader); a plain NAME runs on `machine`.
     The names are the namespaces cameras.yaml fills (/NAME/mjpeg_camera/...). -->
<launch>
  <arg name="camera_names"/>
  <arg name="machine" default="central"/>
  <arg name="host_user" default="$(optenv USER root)"/>
  <arg name="host_env_loader" default="/opt/multicam_localization/env.sh"/>
  <arg name="ingest" default="true"/>
  <arg name="detect" default="true"/>
  <arg name="half_resolution" default="true"/>
  <arg name="nodelet" default="false" doc="each camera's ingest and detector as nodelets in one manager"/>
  <arg name="track_class" default=""/>
  <arg name="entry" value="$(eval (arg('camera_names').split() + [''])[0])"/>
  <arg name="rest" value="$(eval ' '.join(arg('camera_names').split()[1:]))"/>
  <arg name="camera" value="$(eval entry.split('@')[0])"/>
  <arg name="host" value="$(eval (entry.split('@') + [''])[1])"/>

  <machine if="$(eval host != '')" name="$(arg host)" address="$(arg host)" user="$(arg host_user)"
           env-loader="$(arg host_env_loader)"/>
  <include if="$(eval entry != '')" file="$(find multicam_localization)/launch/lab_camera.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="machine" value="$(eval host if host != '' else machine)"/>
    <arg name="ingest" value="$(arg ingest)"/>
    <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>
  <include if="$(eval rest != '')" file="$(find multicam_localization)/launch/lab_cameras.launch">
    <arg name="camera_names" value="$(arg rest)"/>
    <arg name="machine" value="$(arg machine)"/>
    <arg name="host_user" value="$(arg host_user)"/>
    <arg name="host_env_loader" value="$(arg host_env_loader)"/>
    <arg name="ingest" value="$(arg ingest)"/>
    <arg name="detect" value="$(arg detect)"/>
    <arg name="half_resolution" value="$(arg half_resolution)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
    <arg name="track_class" value="$(arg track_class)"/>
  </include>
</launch>
