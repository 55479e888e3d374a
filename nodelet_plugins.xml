<library path="lib/libmulticam_localization_nodelets">
  <class name="multicam_localization/MjpegCamera" type="mcl::nodelets::MjpegCameraNodelet" base_class_type="nodelet::Nodelet">
    <description>One MJPEG-over-HTTP camera (libcurl, reconnecting): image_raw/compressed (bytes unchanged), image_raw (bgr8, decoded only when subscribed), camera_info, set_camera_info.</description>
  </class>
  <class name="multicam_localization/StereoAvoidance" type="mcl::nodelets::StereoAvoidanceNodelet" base_class_type="nodelet::Nodelet">
    <description>Disparity (BM/SGBM + WLS) and a 3x3 escape-direction grid from a stereo pair (see stereo_avoidance).</description>
  </class>
</library>
