# sim_lab: the simulated lab (mcl::sim default lab). Loaded into the node's private namespace.
seed: 1                 # same seed -> byte-identical frames
fps: 10.0               # MJPEG frame rate per camera (1..30), as in the lab
# Camera timing (mcl::sim::CameraTiming, docs/sim_lab.md):
#   free-running: every camera on its own clock, as in a real lab: a random phase over the whole
#     frame period, capture rate off by up to +-100 ppm, frames reach the host 40 +- 15 ms after
#     exposure (never under 5 ms), 1 % of frames lost, X-Timestamp in the camera's own clock (off by
#     up to +-50 ms, +-20 ppm), and cam2 sends no X-Timestamp at all (drawn from ~seed).
#   synchronized: one shared trigger, exact stamps, no latency, no drops (tests that need exact stamps).
# The true values are published as ~<camera>/timing/*, each frame's exposure on ~<camera>/frame_truth.
timing: free-running
# Appearance (mcl::sim::AppearanceParams, docs/lab-appearance.md):
#   clean: one steady light, identical cameras, global shutter (the rostests' lab);
#   lab: per-camera exposure and white balance with auto-exposure drift, a light switched off at
#     20 s, daylight ramp, specular marker, objects and a walking person in the marker's colour,
#     people walking past cam1 and cam3, 30 ms rolling shutter.
appearance: clean       # sim_lab.launch appearance:= sets it (and the detectors' rolling-shutter readout to match)
speed_mps: 0.16         # top speed of the scripted loop, (0, 1] m/s (arcs scale with it: same path, faster)
# One-camera stretch: from blind_from_s to blind_until_s (sim time) every camera but blind_all_but
# renders the room without the robot, so only that camera sees it ("" = off).
blind_all_but: ""
blind_from_s: 20.0
blind_until_s: 26.0
jpeg_quality: 10        # as in the lab (seed 001)
noise_sigma: 2.0        # sensor noise, grey levels
exposure_s: 0.0         # motion blur exposure (0: none)
undistorted: false      # true: cameras without lens distortion
base_port: 0            # 0: free ports chosen by the kernel; N: cam i on N + i (127.0.0.1 only)
tick_rate_hz: 50.0      # wheel_ticks and ground_truth rate
wheel_slip_sigma: 0.003 # per path segment each wheel turns (1 + N(0, 0.003)) x the ground motion (~robot.yaml slip model)
tick_noise: 2           # +-2 ticks of counter noise
cmd_vel_timeout_s: 0.5  # after cmd_vel stops for this long the robot stops (the script is not resumed)
camera_info_dir: ""     # write the true <camera>.yaml files here ("" = do not write)
truth_prefix: "truth/"  # tf frames of the true camera poses: <prefix><camera>_optical
map_frame: map
base_frame: base_link
# The robot's forward stereo pair (640x480, 10 cm baseline): stereo/left|right/image_raw + camera_info,
# tf base_link -> stereo_left_optical / stereo_right_optical. Rendered only while subscribed.
stereo: true
stereo_rate_hz: 5.0      # 0.5..30 (ROS time); bench_sim_stereo: ~37 CPU-ms per pair
stereo_supersampling: 1  # rays per pixel per axis (1..4); 2 costs ~4x the CPU
stereo_ns: stereo
stereo_frame_prefix: stereo_
