# Result of the stereo obstacle-avoidance grid for one stereo frame.

# stamp: the left image stamp; frame_id: the left rectified optical frame.
std_msgs/Header header
# The disparity map is split in a 3x3 grid, cells numbered row-major from the top-left:
#   0 1 2
#   3 4 5
#   6 7 8
# occupancy[i]: share (0..1) of the cell's valid pixels nearer than threat_distance_m and not floor
# (floor removal: the node's ~ground_frame and min_obstacle_height_m parameters).
float32[9] occupancy
# valid_fraction[i]: share (0..1) of the cell's pixels with a valid disparity.
float32[9] valid_fraction
# Nearest obstacle depth (z along the optical axis) in each cell in metres, robust to a few
# mismatched pixels: only 1 % (the nearest_percentile parameter) of the cell's valid pixels are
# nearer obstacles. +inf when no valid pixel is an obstacle.
float32[9] nearest_m
# The escape cell: the least occupied one (with hysteresis against flicker).
uint8 chosen_cell
# Angles from the optical axis to the chosen cell's centre, from the rectified camera matrix:
# yaw positive to the right (+x), pitch positive downwards (+y), in radians.
float64 yaw_rad
float64 pitch_rad
# True when any cell's occupancy exceeds the threat threshold.
bool threat
# Distance under which a pixel counts as an obstacle, in metres.
float32 threat_distance_m
