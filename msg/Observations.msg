# Everything one detector found in one camera image.

# stamp: the stamp of the image the detections come from; frame_id: that camera's optical frame
# (z forward, x right, y down), e.g. "cam1_optical".
std_msgs/Header header
# camera_name as in camera_info (matches the camera_info file / camera_info_manager name).
string camera_name
# Size of the full-resolution image the pixel coordinates refer to.
uint32 image_width
uint32 image_height
# Which detector produced these: "blob", "checkerboard" or "apriltag".
string detector
# Detections; empty when nothing was found (the message is still published, so consumers can tell
# "nothing seen" from "camera silent").
multicam_localization/Observation[] observations
# Checkerboard detector only: the board size in inner corners (0 otherwise).
uint32 board_cols
uint32 board_rows
