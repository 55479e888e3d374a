#include "multicam_localization/sim/lab_params.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

namespace mcl::sim {

namespace {

// Six numbered points around the board, irregular so the numbering is unambiguous.
std::vector<ReferencePoint> default_reference_points(const Eigen::Vector2d& c) {
  std::vector<ReferencePoint> points;
  const std::vector<Eigen::Vector2d> around = {{-0.8, -0.65}, {0.8, -0.65}, {0.95, 0.15},
                                               {0.5, 0.75},   {-0.55, 0.7}, {-0.95, 0.05}};
  for (size_t i = 0; i < around.size(); ++i) {
    const Eigen::Vector2d p = c + around[i];
    points.push_back({static_cast<int>(i + 1), Eigen::Vector3d(p.x(), p.y(), 0.0)});
  }
  return points;
}

// The floor's calibration targets around the room centre c: the checkerboard and four tags.
void set_default_floor_targets(LabParams& lab, const Eigen::Vector2d& c) {
  // 9x6 inner corners, 10 cm squares (1.0 m x 0.7 m of squares), centred in the room.
  lab.board.cols = 9;
  lab.board.rows = 6;
  lab.board.square_size_m = 0.10;
  lab.board.origin_m = c - Eigen::Vector2d(0.4, 0.25);
  lab.board.yaw_rad = 0.0;

  lab.tags = {{0, c + Eigen::Vector2d(0.0, -0.62), 0.0, 0.16},
              {1, c + Eigen::Vector2d(0.0, 0.62), 0.0, 0.16},
              {2, c + Eigen::Vector2d(1.2, -0.3), M_PI / 2.0, 0.16},
              {3, c + Eigen::Vector2d(-1.2, 0.35), -M_PI / 2.0, 0.16}};
}

// Cameras in the room corners, about 2 m high, looking at the centre; each a bit different
// (intrinsics, distortion, height, aim, roll), as real mounts are. A lab with more than four adds
// them in the middles of the walls (bottom, top, left, right), so the first four never move. Those
// are 1.6 m nearer the robot's loop: wide lenses (fx ~850 px, 74 x 46 degrees) aimed a little
// higher see both the floor targets in the centre and the marker across the room.
struct Mount {
  double sx, sy, height, fx, fy, cx, cy, k1, k2, p1, p2, k3, aim_dx, aim_dy, roll_deg, aim_z;
};
const Mount kDefaultMounts[LabParams::kMaxDefaultCameras] = {
    {-1, -1, 2.00, 1255.0, 1253.2, 641.3, 358.2, -0.112, 0.085, 0.0006, -0.0004, -0.010, 0.05, -0.03, 1.2, 0.6},
    {+1, -1, 2.05, 1249.6, 1251.0, 637.8, 362.4, -0.124, 0.102, -0.0003, 0.0005, -0.020, -0.04, 0.02, -0.8, 0.6},
    {+1, +1, 1.95, 1261.9, 1259.7, 643.0, 356.9, -0.105, 0.071, 0.0004, 0.0002, 0.000, 0.03, 0.05, 0.5, 0.6},
    {-1, +1, 2.10, 1252.4, 1250.8, 635.6, 361.1, -0.118, 0.093, -0.0005, -0.0003, -0.015, -0.02, -0.04, -1.5, 0.6},
    {0, -1, 2.02, 852.3, 851.1, 639.5, 359.8, -0.198, 0.046, 0.0002, -0.0006, -0.004, 0.04, 0.02, 0.9, 0.7},
    {0, +1, 2.08, 848.7, 847.9, 642.2, 361.7, -0.205, 0.052, -0.0004, 0.0003, -0.006, -0.03, -0.02, -1.1, 0.7},
    {-1, 0, 1.98, 855.1, 853.6, 636.9, 357.6, -0.192, 0.041, 0.0005, 0.0001, -0.003, 0.02, 0.04, 0.7, 0.7},
    {+1, 0, 2.04, 850.8, 850.2, 640.4, 363.0, -0.201, 0.049, -0.0002, -0.0005, -0.005, -0.05, -0.01, -0.6, 0.62}};

// Default camera i (cam<i + 1>) on its mount, in a room of floor_size_m around the centre c.
LabCamera default_camera(int i, const Eigen::Vector2d& c, const Eigen::Vector2d& floor_size_m) {
  const double inset = 0.15;
  const Mount& m = kDefaultMounts[i];
  LabCamera cam;
  cam.name = "cam" + std::to_string(i + 1);
  cam.width = 1280;
  cam.height = 720;
  cam.fx = m.fx;
  cam.fy = m.fy;
  cam.cx = m.cx;
  cam.cy = m.cy;
  cam.D = {m.k1, m.k2, m.p1, m.p2, m.k3};
  cam.position_m = {c.x() + m.sx * (floor_size_m.x() / 2.0 - inset), c.y() + m.sy * (floor_size_m.y() / 2.0 - inset),
                    m.height};
  cam.look_at_m = {c.x() + m.aim_dx, c.y() + m.aim_dy, m.aim_z};
  cam.roll_rad = m.roll_deg * M_PI / 180.0;
  return cam;
}

// The default robot around the room centre c.
void set_default_robot(LabRobot& robot, const Eigen::Vector2d& c) {
  // A rounded-square loop of half-width 1.25 m around the centre (outside the reference points),
  // ~60 s per lap, starting mid-way along the bottom side heading +x.
  robot.path = rounded_square_path(1.25, 0.6, 0.16, 0.13);
  robot.start = {c.x(), c.y() - 1.25, 0.0};
  // A real floor: each wheel slips a little differently per path segment, and the counters jitter.
  robot.wheel_slip_sigma = 0.003;
  robot.drive.marker_radius_m = 0.06;  // a 12 cm ball, as config/robot.yaml
  robot.tick_noise = 2;
}

}  // namespace

LabParams LabParams::default_lab(int num_cameras) {
  if (num_cameras < 1 || num_cameras > kMaxDefaultCameras) {
    throw std::invalid_argument("the default lab has 1 to " + std::to_string(kMaxDefaultCameras) +
                                " cameras (4 in the corners, then the middles of the walls), not " +
                                std::to_string(num_cameras));
  }
  LabParams lab;
  // Room: 6 m x 6 m; the map origin is reference point 1, so the room centre sits at (0.8, 0.65).
  lab.floor_min_m = {-2.2, -2.35};
  lab.floor_size_m = {6.0, 6.0};
  const Eigen::Vector2d c = lab.floor_centre();
  lab.reference_points = default_reference_points(c);
  set_default_floor_targets(lab, c);
  // Boxes near the walls, outside the robot's loop and out of the calibration area; the first stands
  // ahead of the robot on its first straight (for the stereo pair).
  lab.obstacles = {{c + Eigen::Vector2d(2.35, -1.1), 0.2, {0.45, 0.45, 0.55}, {60.0, 110.0, 160.0}},
                   {c + Eigen::Vector2d(-1.0, 2.4), 0.0, {0.8, 0.35, 0.75}, {140.0, 100.0, 70.0}},
                   {c + Eigen::Vector2d(-2.4, -1.5), -0.3, {0.4, 0.6, 0.45}, {105.0, 125.0, 105.0}}};
  for (int i = 0; i < num_cameras; ++i) lab.cameras.push_back(default_camera(i, c, lab.floor_size_m));
  set_default_robot(lab.robot, c);
  return lab;
}

void LabParams::resolve_timing(uint64_t seed) {
  if (camera_timing.empty()) camera_timing = timing_for_preset(timing, static_cast<int>(cameras.size()), fps, seed);
}

double LabParams::path_speed_mps() const {
  double v = 0.0;
  for (const auto& seg : robot.path) v = std::max(v, seg.v_mps());
  return v;
}

void LabParams::set_path_speed(double speed_mps) {
  if (!(speed_mps > 0.0 && speed_mps <= kMaxPathSpeedMps)) {
    std::ostringstream err;
    err << "path speed must be in (0, " << kMaxPathSpeedMps << "] m/s, got " << speed_mps;
    throw std::invalid_argument(err.str());
  }
  const double now = path_speed_mps();
  if (!(now > 0.0)) throw std::invalid_argument("the scripted path has no forward motion to scale");
  // One factor for every segment: the same path, driven faster (arcs and turns included).
  const double k = speed_mps / now;
  for (auto& seg : robot.path) {
    seg.speed_mps *= k;
    seg.yaw_rate_radps *= k;
  }
}

// Kept long: a flat list of field checks, in the order their messages appear.
std::string LabParams::validate() const {
  std::ostringstream err;
  if (!(floor_size_m.x() > 0.0 && floor_size_m.y() > 0.0)) err << "floor_size_m must be positive; ";
  if (!(wall_height_m > 0.0)) err << "wall_height_m must be positive; ";
  if (!(reference_point_radius_m > 0.0)) err << "reference_point_radius_m must be positive; ";
  std::set<int> ids;
  for (const auto& p : reference_points) {
    if (!ids.insert(p.id).second) err << "reference point id " << p.id << " is used twice; ";
  }
  if (board.enabled && (board.cols < 2 || board.rows < 2 || !(board.square_size_m > 0.0) || board.margin_m < 0.0)) {
    err << "board needs cols, rows >= 2, square_size_m > 0 and margin_m >= 0; ";
  }
  std::set<int> tag_ids;
  for (const auto& t : tags) {
    if (t.id < 0 || t.id >= 587) err << "tag id " << t.id << " is not a tag36h11 id (0..586); ";
    if (!(t.size_m > 0.0)) err << "tag " << t.id << " needs size_m > 0; ";
    if (!tag_ids.insert(t.id).second) err << "tag id " << t.id << " is used twice; ";
  }
  for (const auto& b : obstacles) {
    if (!(b.size_m.minCoeff() > 0.0)) err << "obstacle sizes must be positive; ";
  }
  if (cameras.empty()) err << "no cameras: give at least one; ";
  std::set<std::string> names;
  for (const auto& c : cameras) {
    if (c.name.empty() || !names.insert(c.name).second)
      err << "camera names must be unique and non-empty ('" << c.name << "'); ";
    if (c.width < 16 || c.height < 16 || !(c.fx > 0.0) || !(c.fy > 0.0))
      err << "camera " << c.name << " needs size >= 16 px and fx, fy > 0; ";
    if (c.D.size() != 5 && !c.D.empty())
      err << "camera " << c.name << ": D must hold 5 plumb_bob coefficients (or none); ";
    if ((c.look_at_m - c.position_m).norm() < 1e-6) err << "camera " << c.name << ": look_at_m equals position_m; ";
    const Eigen::Vector2d xy = c.position_m.head<2>() - floor_min_m;
    if (xy.x() <= 0.0 || xy.y() <= 0.0 || xy.x() >= floor_size_m.x() || xy.y() >= floor_size_m.y() ||
        c.position_m.z() <= 0.0 || c.position_m.z() >= wall_height_m) {
      err << "camera " << c.name << " must be inside the room (above the floor rectangle, below wall_height_m); ";
    }
  }
  if (render.supersampling < 1 || render.supersampling > 8) err << "render.supersampling must be 1..8; ";
  if (render.robot_supersampling < 1 || render.robot_supersampling > 8)
    err << "render.robot_supersampling must be 1..8; ";
  if (render.noise_sigma < 0.0 || render.vignetting < 0.0 || render.vignetting >= 1.0)
    err << "render.noise_sigma must be >= 0 and vignetting in [0, 1); ";
  if (render.exposure_s < 0.0 || render.motion_blur_samples < 1)
    err << "render.exposure_s must be >= 0 and motion_blur_samples >= 1; ";
  if (render.jpeg_quality < 1 || render.jpeg_quality > 100) err << "render.jpeg_quality must be 1..100; ";
  if (!(render.floor_texel_m > 0.0) || floor_size_m.maxCoeff() / render.floor_texel_m > 16000.0) {
    err << "render.floor_texel_m must be > 0 and give at most 16000 texels per side; ";
  }
  if (render.light_dir_map.norm() < 1e-9) err << "render.light_dir_map must be non-zero; ";
  if (!(fps > 0.0 && fps <= 100.0)) err << "fps must be in (0, 100]; ";
  err << appearance.validate();
  if (!camera_timing.empty() && camera_timing.size() != cameras.size())
    err << "camera_timing has " << camera_timing.size() << " entries for " << cameras.size() << " cameras; ";
  for (size_t i = 0; i < camera_timing.size() && i < cameras.size(); ++i) {
    const std::string problem = camera_timing[i].validate();
    if (!problem.empty()) err << "camera " << cameras[i].name << " timing: " << problem << "; ";
  }
  if (one_camera_stretch.enabled()) {
    bool found = false;
    for (const auto& c : cameras) found = found || c.name == one_camera_stretch.camera;
    if (!found) err << "one_camera_stretch.camera '" << one_camera_stretch.camera << "' is not a camera of the lab; ";
    if (!(one_camera_stretch.end_s > one_camera_stretch.start_s && one_camera_stretch.start_s >= 0.0))
      err << "one_camera_stretch needs 0 <= start_s < end_s; ";
  }
  if (stereo.enabled && (stereo.width < 16 || stereo.height < 16 || !(stereo.fx > 0.0) || !(stereo.baseline_m > 0.0) ||
                         stereo.supersampling < 1 || stereo.supersampling > 4)) {
    err << "stereo needs size >= 16 px, fx > 0, baseline_m > 0 and supersampling 1..4; ";
  }
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

}  // namespace mcl::sim
