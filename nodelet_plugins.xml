<library path="lib/libmulticam_localization_nodelets">
  <class name="multicam_localization/MjpegCamera" type="mcl::nodelets::MjpegCameraNodelet" base_class_type="nodelet::Nodelet">
    <description>One MJPEG-over-HTTP camera (libcurl, reconnecting): image_raw/compressed (bytes unchanged), image_raw (bgr8, decoded only when subscribed), camera_info, set_camera_info.</description>
  </class>
  <class name="multicam_localization/BlobDetector" type="mcl::nodelets::BlobDetectorNodelet" base_class_type="nodelet::Nodelet">
    <description>Colour blobs (HSV classes, z-sigma refinement, circularity, moments centroid with covariance): image_raw or image_raw/compressed -> blobs (multicam_localization/Observations).</description>
  </class>
  <class name="multicam_localization/CheckerboardDetector" type="mcl::nodelets::CheckerboardDetectorNodelet" base_class_type="nodelet::Nodelet">
    <description>Chessboard inner corners in canonical order: image_raw -> corners (multicam_localization/Observations).</description>
  </class>
  <class name="multicam_localization/AprilTagDetector" type="mcl::nodelets::AprilTagDetectorNodelet" base_class_type="nodelet::Nodelet">
    <description>AprilTags (libapriltag): image_raw -> tags (multicam_localization/Observations), optional tf poses.</description>
  </class>
  <class name="multicam_localization/StereoAvoidance" type="mcl::nodelets::StereoAvoidanceNodelet" base_class_type="nodelet::Nodelet">
    <description>Disparity (BM/SGBM + WLS) and a 3x3 escape-direction grid from a stereo pair (see stereo_avoidance).</description>
  </class>
</library>
