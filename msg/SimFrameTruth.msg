# The truth about one frame of a simulated camera (sim_lab ~<camera>/frame_truth), for evaluation:
# when it was really exposed, the X-Timestamp it sent (if any), when it was handed to its MJPEG server.
Header header          # stamp: the true exposure instant (ROS time); frame_id: <camera>_optical
string camera
int64 index            # frame number of this camera (0, 1, ... from the start of sim_lab)
time exposure          # = header.stamp
time arrival           # when sim_lab published it to the camera's server (the modelled arrival, or later if rendering lagged)
bool has_camera_stamp  # false: the camera sends no X-Timestamp
time camera_stamp      # the X-Timestamp sent (the camera's own clock), when has_camera_stamp
bool dropped           # lost in transport: never published (arrival = when it would have arrived)
