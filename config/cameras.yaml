# Four Raspberry Pi cameras running mjpg-streamer (1280x720, JPEG quality 10, 10 fps) on the lab
# router. Loaded by launch/lab.launch and launch/cameras.launch at the root namespace: /camN/mjpeg_camera/<param>.
# camera_info_url: file:// or package:// camera_info YAML. The config/camera_info/camN.yaml files
# named below do not exist in a fresh checkout: the intrinsic calibrator's first save creates each
# one (through the camera's set_camera_info). Until then the node publishes an uncalibrated
# camera_info with the image size and its diagnostics warn that camera_info_url does not load.
# Names: every block is a camera (its namespace). `rosrun multicam_localization lab_launch.py
# [--cameras FILE] [args]` starts lab.launch with the cameras listed here, in this order (add a
# block for a fifth camera; an optional `host: <name>` in a block runs that camera's ingest and
# detection on that host). With plain `roslaunch ... lab.launch`, camera_names (default
# "cam1 cam2 cam3 cam4", NAME@HOST for a host) must match the blocks below.
cam1:
  mjpeg_camera:
    camera_name: cam1
    url: "http://192.168.1.101:8080/?action=stream"
    camera_info_url: "package://multicam_localization/config/camera_info/cam1.yaml"
    stall_timeout_s: 2.0
cam2:
  mjpeg_camera:
    camera_name: cam2
    url: "http://192.168.1.102:8080/?action=stream"
    camera_info_url: "package://multicam_localization/config/camera_info/cam2.yaml"
    stall_timeout_s: 2.0
cam3:
  mjpeg_camera:
    camera_name: cam3
    url: "http://192.168.1.103:8080/?action=stream"
    camera_info_url: "package://multicam_localization/config/camera_info/cam3.yaml"
    stall_timeout_s: 2.0
cam4:
  mjpeg_camera:
    camera_name: cam4
    # A camera behind HTTP auth: the credentials live in a file only you can read, one line
    # user:password (printf 'lab:secret\n' > ~/.ros/cam4.credentials; chmod 600 ~/.ros/cam4.credentials).
    # ~username/~password (or user:pass@ in the URL) still work but are readable by anyone on the
    # ROS master (rosparam get, roslaunch --dump-params); the node warns when they are used.
    url: "http://192.168.1.104:8080/?action=stream"
    # credentials_file: "/home/lab/.ros/cam4.credentials"
    camera_info_url: "package://multicam_localization/config/camera_info/cam4.yaml"
    stall_timeout_s: 2.0
