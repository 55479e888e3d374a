// Everything that defines the simulated lab: floor, calibration targets, cameras, robot, obstacles
// and rendering options. `LabParams::default_lab()` is the embedded default (4 cameras 1280x720 in
// the corners of a 6 m x 6 m room, 6 orange reference points, a 9x6 checkerboard, 4 tag36h11 tags).
//
// Frames: `map` is defined by the reference points (point 1 at the origin, x towards point 2, z up);
// the floor is z = 0. Cameras are given by position and look-at point; their optical frame is
// z forward, x right, y down (REP-103 optical).
#pragma once

#include "multicam_localization/sim/appearance.hpp"
#include "multicam_localization/sim/camera_timing.hpp"
#include "multicam_localization/sim/robot.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mcl::sim {

struct LabCamera {
  std::string name = "cam1";  // also the tf frame prefix: <name>_optical
  int width = 1280;
  int height = 720;
  double fx = 1255.0, fy = 1255.0, cx = 639.5, cy = 359.5;
  std::vector<double> D = std::vector<double>(5, 0.0);  // plumb_bob k1 k2 p1 p2 k3 (all zero = no distortion)
  Eigen::Vector3d position_m{0.0, 0.0, 2.0};            // optical centre in map
  Eigen::Vector3d look_at_m{0.0, 0.0, 0.0};             // point on the optical axis, in map
  double roll_rad = 0.0;  // rotation about the optical axis (positive: clockwise in the image)
};

struct ReferencePoint {
  int id = 1;                  // the number printed next to it (1-based, as in the lab)
  Eigen::Vector3d position_m;  // centre of the disc in map (on the floor: z = 0)
};

// A printed checkerboard lying on the floor. Inner corner (col c, row r) is at
// origin + c * square * x_board + r * square * y_board, with x_board = (cos yaw, sin yaw, 0) and
// y_board = (-sin yaw, cos yaw, 0); corners are numbered row-major: index = r * cols + c. The square
// whose lower-left (in board coordinates) corner is at (i, j) squares is black when i + j is even
// (i, j from -1), and a white margin of `margin_m` surrounds the squares.
struct FloorCheckerboard {
  bool enabled = true;
  int cols = 9;  // inner corners along x_board
  int rows = 6;  // inner corners along y_board
  double square_size_m = 0.10;
  Eigen::Vector2d origin_m{0.0, 0.0};
  double yaw_rad = 0.0;
  double margin_m = 0.06;
};

// A tag36h11 tag lying on the floor, bitmap from libapriltag (apriltag_to_image). `size_m` is the
// edge of the black square (apriltag_ros' convention); the white border outside it is drawn too.
// Seen from above, the bitmap reads normally with its top edge towards +y_tag, where
// x_tag = (cos yaw, sin yaw, 0).
struct FloorTag {
  int id = 0;
  Eigen::Vector2d centre_m{0.0, 0.0};
  double yaw_rad = 0.0;
  double size_m = 0.16;
};

// An axis-aligned (in its own yaw) box standing on the floor: an obstacle for the stereo pair.
struct BoxObstacle {
  Eigen::Vector2d centre_m{0.0, 0.0};
  double yaw_rad = 0.0;
  Eigen::Vector3d size_m{0.4, 0.4, 0.5};  // length (x), width (y), height (z)
  Eigen::Vector3d bgr{60.0, 110.0, 160.0};
};

// Forward-looking stereo pair on the robot (rectified, parallel: identical K, baseline along -x of
// the right camera's optical frame).
struct RobotStereoPair {
  bool enabled = true;
  int width = 640;
  int height = 480;
  double fx = 520.0;
  double baseline_m = 0.10;
  double height_m = 0.30;   // optical centres above base_link
  double forward_m = 0.16;  // ahead of base_link
  int supersampling = 2;    // s x s rays per pixel (1: one ray, about 4x cheaper)
};

struct RenderParams {
  double floor_texel_m = 0.002;  // floor texture resolution
  int supersampling = 3;         // static scene: s x s rays per pixel (floor, walls, obstacles)
  int robot_supersampling = 4;   // robot edges: s x s rays per edge pixel
  double noise_sigma = 2.0;      // Gaussian sensor noise (grey levels, per channel); 0 = none
  double vignetting = 0.15;      // relative brightness loss in the image corners; 0 = none
  double exposure_s = 0.0;       // motion blur: exposure time centred on the frame time; 0 = none
  int motion_blur_samples = 5;   // robot renders averaged over the exposure
  int jpeg_quality = 10;         // as in the lab (seed 001)
  double ambient = 0.45;         // shading of the robot and obstacles: ambient + diffuse * max(0, n.l)
  double diffuse = 0.65;
  Eigen::Vector3d light_dir_map{0.3, -0.4, 1.0};  // towards the light
};

// A stretch of time during which every camera but one renders the room without the robot, as if
// the others were blinded: only `camera` sees (and can localize) the robot. Empty camera: none.
struct OneCameraStretch {
  std::string camera;    // the camera that keeps seeing the robot
  double start_s = 0.0;  // [start_s, end_s) in sim time
  double end_s = 0.0;
  /// True when a camera is named (the stretch is on).
  bool enabled() const { return !camera.empty(); }
  // True when `other` (a camera name) is blinded at time t.
  bool blinds(const std::string& other, double t) const {
    return enabled() && other != camera && t >= start_s && t < end_s;
  }
};

struct LabParams {
  // Floor rectangle in map (the room's walls stand on its edges).
  Eigen::Vector2d floor_min_m{-2.2, -2.35};
  Eigen::Vector2d floor_size_m{6.0, 6.0};
  double wall_height_m = 3.0;

  std::vector<ReferencePoint> reference_points;
  double reference_point_radius_m = 0.04;
  Eigen::Vector3d reference_point_bgr{0.0, 110.0, 255.0};  // bright orange
  bool draw_reference_numbers = true;                      // the printed numbers next to the discs

  FloorCheckerboard board;
  std::vector<FloorTag> tags;
  std::vector<BoxObstacle> obstacles;
  std::vector<LabCamera> cameras;
  LabRobot robot;
  RobotStereoPair stereo;
  RenderParams render;

  // Camera timing: when each camera exposes, what stamp it sends, when its frames arrive.
  // `camera_timing` holds one CameraTiming per camera; left empty, resolve_timing() (called by the
  // Lab's constructor) fills it from `timing`, `fps` and the lab's seed.
  TimingPreset timing = TimingPreset::kFreeRunning;
  double fps = 10.0;  // nominal capture rate of every camera
  std::vector<CameraTiming> camera_timing;
  OneCameraStretch one_camera_stretch;

  // Appearance over time (light, exposure, distractors, occluders, rolling shutter): `clean` here;
  // set_appearance() fills it from a preset for this lab.
  AppearanceParams appearance;
  /// Sets `appearance` from the preset, sized for this lab (appearance_for_preset).
  void set_appearance(AppearancePreset preset) { appearance = appearance_for_preset(preset, *this); }

  // Fills camera_timing from the preset when it is empty (no-op otherwise).
  void resolve_timing(uint64_t seed);
  // Scales the speeds of the scripted path (forward speeds and yaw rates, by one factor) so that its
  // fastest forward speed is `speed_mps`. Throws std::invalid_argument outside (0, kMaxPathSpeedMps].
  void set_path_speed(double speed_mps);
  // The fastest forward speed of the scripted path.
  double path_speed_mps() const;
  static constexpr double kMaxPathSpeedMps = 1.0;

  // The embedded default lab (see the file comment), with num_cameras cameras: 1-4 in the
  // corners (cam1..cam4, the default), 5-8 also in the middles of the walls. Throws
  // std::invalid_argument outside [1, kMaxDefaultCameras].
  static LabParams default_lab(int num_cameras = 4);
  static constexpr int kMaxDefaultCameras = 8;
  // Centre of the floor rectangle.
  Eigen::Vector2d floor_centre() const { return floor_min_m + floor_size_m / 2.0; }
  // Empty when usable; otherwise what is wrong and what to change.
  std::string validate() const;
};

}  // namespace mcl::sim
