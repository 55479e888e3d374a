#include "sim_lab_params.hpp"

#include "multicam_localization/motion/robot_params.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "robot_config_param.hpp"

#include <optional>
#include <stdexcept>

namespace mcl::nodelets {

namespace {

// The default lab with ~num_cameras cameras and the robot of ~robot_config.
sim::LabParams default_lab_from_params(const ros::NodeHandle& pnh) {
  sim::LabParams cfg;
  // The camera count first: everything per camera (timing, appearance) follows the list.
  try {
    cfg = sim::LabParams::default_lab(pnh.param("num_cameras", 4));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("~num_cameras: ") + e.what());
  }
  // The robot's drive and marker offset from robot.yaml, the file wheel_odometry and the localizer
  // read: one set of numbers for the simulated robot and its estimators.
  try {
    if (std::optional<motion::RobotParams> robot = optional_robot_params_from_param(pnh)) cfg.robot.drive = *robot;
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("~robot_config: ") + e.what());
  }
  return cfg;
}

// The rest of the lab: frame rate and timing, path speed, blinding, rendering, wheel noise,
// distortion, appearance and the stereo pair.
void read_lab_params(const ros::NodeHandle& pnh, SimLabOptions& o) {
  auto& cfg = o.lab;
  o.fps = pnh.param("fps", o.fps);
  if (!(o.fps >= 1.0 && o.fps <= 30.0))
    throw std::invalid_argument("~fps must be in [1, 30], got " + std::to_string(o.fps));
  cfg.fps = o.fps;
  // Camera timing: free-running (own clocks, latency, drops) unless a test needs exact stamps.
  try {
    cfg.timing = sim::timing_preset_from_name(pnh.param<std::string>("timing", sim::name_of(cfg.timing)));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("~timing: ") + e.what());
  }
  const double speed = pnh.param("speed_mps", cfg.path_speed_mps());
  try {
    cfg.set_path_speed(speed);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("~speed_mps: ") + e.what());
  }
  cfg.one_camera_stretch.camera = pnh.param<std::string>("blind_all_but", "");
  cfg.one_camera_stretch.start_s = pnh.param("blind_from_s", 20.0);
  cfg.one_camera_stretch.end_s = pnh.param("blind_until_s", 26.0);
  cfg.render.jpeg_quality = pnh.param("jpeg_quality", cfg.render.jpeg_quality);
  cfg.render.noise_sigma = pnh.param("noise_sigma", cfg.render.noise_sigma);
  cfg.render.exposure_s = pnh.param("exposure_s", cfg.render.exposure_s);
  // Wheel slip and encoder noise, so odometry drifts as on a real floor (0 = ideal wheels).
  cfg.robot.wheel_slip_sigma = pnh.param("wheel_slip_sigma", cfg.robot.wheel_slip_sigma);
  cfg.robot.tick_noise = pnh.param("tick_noise", cfg.robot.tick_noise);
  if (!(cfg.robot.wheel_slip_sigma >= 0.0 && cfg.robot.wheel_slip_sigma < 0.5) || cfg.robot.tick_noise < 0)
    throw std::invalid_argument("~wheel_slip_sigma must be in [0, 0.5) and ~tick_noise >= 0");
  if (pnh.param("undistorted", false)) {
    for (auto& c : cfg.cameras) c.D.assign(5, 0.0);
  }
  // Appearance: clean (steady light, identical cameras) or lab (light, exposure, distractors,
  // occluders, rolling shutter).
  try {
    cfg.set_appearance(sim::appearance_preset_from_name(pnh.param<std::string>("appearance", "clean")));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("~appearance: ") + e.what());
  }
  cfg.stereo.enabled = pnh.param("stereo", true);
  cfg.stereo.supersampling = pnh.param("stereo_supersampling", 1);
}

// The node's own options: frames, rates, seed, ports, files and the camera dropped for tests.
void read_node_params(const ros::NodeHandle& pnh, SimLabOptions& o) {
  o.map_frame = pnh.param<std::string>("map_frame", o.map_frame);
  o.base_frame = pnh.param<std::string>("base_frame", o.base_frame);
  o.cmd_vel_timeout_s = pnh.param("cmd_vel_timeout_s", o.cmd_vel_timeout_s);
  o.tick_rate_hz = pnh.param("tick_rate_hz", o.tick_rate_hz);
  if (!(o.tick_rate_hz > 0.0 && o.tick_rate_hz <= 1000.0))
    throw std::invalid_argument("~tick_rate_hz must be in (0, 1000]");
  const int seed = pnh.param("seed", 1);
  if (seed < 0) throw std::invalid_argument("~seed must be >= 0");
  o.seed = static_cast<uint64_t>(seed);
  o.base_port = pnh.param("base_port", o.base_port);
  o.camera_info_dir = pnh.param<std::string>("camera_info_dir", "");
  o.truth_prefix = pnh.param<std::string>("truth_prefix", o.truth_prefix);
  // A camera that goes offline mid-run (its server closes, as an unplugged IP camera): for tests.
  const std::string drop = pnh.param<std::string>("drop_camera", "");
  o.drop_after_s = pnh.param("drop_after_s", o.drop_after_s);
  for (size_t i = 0; i < o.lab.cameras.size(); ++i)
    if (o.lab.cameras[i].name == drop) o.drop_camera = static_cast<int>(i);
  if (!drop.empty() && o.drop_camera < 0)
    throw std::invalid_argument("~drop_camera '" + drop + "' is not a camera of the lab");
}

}  // namespace

SimLabOptions sim_lab_options_from_params(const ros::NodeHandle& pnh) {
  SimLabOptions o;
  o.lab = default_lab_from_params(pnh);
  read_lab_params(pnh, o);
  read_node_params(pnh, o);
  const std::string problem = o.lab.validate();
  if (!problem.empty())
    throw std::invalid_argument("sim_lab parameters (~blind_all_but, ~blind_from_s, ~blind_until_s, ...): " + problem);
  return o;
}

std::vector<geometry_msgs::TransformStamped> truth_camera_transforms(const sim::Lab& lab, const std::string& map_frame,
                                                                     const std::string& prefix) {
  std::vector<geometry_msgs::TransformStamped> tfs;
  for (int i = 0; i < lab.num_cameras(); ++i)
    tfs.push_back(ros_glue::to_transform_stamped_msg(lab.T_map_camera(i), ros::Time(), map_frame,
                                                     prefix + lab.camera_name(i) + "_optical"));
  return tfs;
}

void set_timing_params(ros::NodeHandle& pnh, const sim::Lab& lab) {
  pnh.setParam("timing_resolved", sim::name_of(lab.config().timing));
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const sim::CameraTiming& t = lab.camera_timing()[static_cast<size_t>(i)];
    const std::string ns = lab.camera_name(i) + "/timing/";
    pnh.setParam(ns + "period_s", t.period_s());
    pnh.setParam(ns + "phase_s", t.phase_s);
    pnh.setParam(ns + "rate_drift", t.rate_drift);
    pnh.setParam(ns + "sends_timestamp", t.sends_timestamp);
    pnh.setParam(ns + "stamp_offset_s", t.stamp_offset_s);
    pnh.setParam(ns + "stamp_drift", t.stamp_drift);
    pnh.setParam(ns + "latency_mean_s", t.latency_mean_s);
    pnh.setParam(ns + "latency_jitter_s", t.latency_jitter_s);
    pnh.setParam(ns + "drop_probability", t.drop_probability);
  }
}

multicam_localization::SimFrameTruth to_frame_truth_msg(const sim::FrameEvent& e, const ros::Time& start,
                                                        const std::string& camera, const ros::Time& published) {
  multicam_localization::SimFrameTruth m;
  m.header.stamp = start + ros::Duration(e.exposure_s);
  m.header.frame_id = camera + "_optical";
  m.camera = camera;
  m.index = e.index;
  m.exposure = m.header.stamp;
  m.arrival = e.dropped ? start + ros::Duration(e.arrival_s) : published;
  m.has_camera_stamp = e.camera_stamp_s.has_value();
  if (e.camera_stamp_s) m.camera_stamp = ros::Time(start.toSec() + *e.camera_stamp_s);
  m.dropped = e.dropped;
  return m;
}

geometry_msgs::PoseStamped to_pose_stamped_msg(const geometry_msgs::TransformStamped& tf) {
  geometry_msgs::PoseStamped pose;
  pose.header = tf.header;
  pose.pose.position.x = tf.transform.translation.x;
  pose.pose.position.y = tf.transform.translation.y;
  pose.pose.position.z = tf.transform.translation.z;
  pose.pose.orientation = tf.transform.rotation;
  return pose;
}

}  // namespace mcl::nodelets
