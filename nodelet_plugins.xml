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
  <class name="multicam_localization/Localizer" type="mcl::nodelets::LocalizerNodelet" base_class_type="nodelet::Nodelet">
    <description>Fuses wheel odometry with camera fixes or per-camera marker observations (FusionFilter): tf map -> odom, ~pose, ~odometry, ~set_pose.</description>
  </class>
  <class name="multicam_localization/Triangulator" type="mcl::nodelets::TriangulatorNodelet" base_class_type="nodelet::Nodelet">
    <description>Multi-view triangulation of the marker from every camera's observations (tf camera poses, camera_info): position, pose, base_pose with covariance.</description>
  </class>
  <class name="multicam_localization/WheelOdometry" type="mcl::nodelets::WheelOdometryNodelet" base_class_type="nodelet::Nodelet">
    <description>Encoder counters (wheel_ticks) -> odom (nav_msgs/Odometry with covariance) and tf odom -> base_link.</description>
  </class>
  <class name="multicam_localization/ExtrinsicCalibrator" type="mcl::nodelets::ExtrinsicCalibratorNodelet" base_class_type="nodelet::Nodelet">
    <description>Camera poses in map from reference points, a floor board or tags (~calibrate), or a waved board (~calibrate_rig); tf_static, atomic rig file.</description>
  </class>
  <class name="multicam_localization/IntrinsicCalibrator" type="mcl::nodelets::IntrinsicCalibratorNodelet" base_class_type="nodelet::Nodelet">
    <description>Chessboard views from image_raw, ~progress, ~calibrate through the camera's set_camera_info.</description>
  </class>
  <class name="multicam_localization/SimLab" type="mcl::nodelets::SimLabNodelet" base_class_type="nodelet::Nodelet">
    <description>The simulated lab: cameras as MJPEG over HTTP, wheel_ticks, ground truth, frame truth, a stereo pair.</description>
  </class>
  <class name="multicam_localization/StereoPairPublisher" type="mcl::nodelets::StereoPairPublisherNodelet" base_class_type="nodelet::Nodelet">
    <description>A stereo pair from image files with its calibration, as a stereo driver publishes it (demos and tests).</description>
  </class>
</library>
