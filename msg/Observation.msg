# One detection in one image (an element of Observations).

# What was detected: blob detector -> colour class index (see class_name); AprilTag detector -> tag
# id; checkerboard detector -> corner index in canonical row-major order (0 = first corner).
int32 label
# Human-readable class: colour class name ("orange", "head"), tag family ("tag36h11"), "checkerboard".
string class_name

# Position in pixels of the full-resolution image (origin at the centre of the top-left pixel,
# x right, y down, as sensor_msgs/CameraInfo and OpenCV). Blob centroid, tag centre, board corner.
float64 x_px
float64 y_px
# Row-major 2x2 covariance of (x_px, y_px) in px^2. All zero means unknown.
float64[4] covariance_px2

# Optional corner set, flattened x0 y0 x1 y1 ... in pixels. AprilTags: the 4 corners in libapriltag's
# order (counter-clockwise in the image, starting bottom-left of the tag's canonical orientation).
float64[] corners_px

# Detector-specific quality in [0, 1] where applicable (blob circularity, normalized tag decision
# margin); 0 when the detector has none.
float64 score
# Area of the blob in px^2 (0 for other detectors).
float64 area_px2
# When these pixels were exposed, in s after header.stamp: with a rolling shutter, the detection's
# row y of an image read out in readout_s is exposed y / height x readout_s after row 0 (0: global
# shutter, or unknown). Predict the marker at header.stamp + exposure_offset_s.
float64 exposure_offset_s
