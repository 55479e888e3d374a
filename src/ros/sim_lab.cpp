#include "multicam_localization/ros/sim_lab.hpp"

#include "multicam_localization/ros/conversions.hpp"

#include <stdexcept>

namespace mcl::ros_glue {

SimLabOptions sim_lab_options_from_params(const ros::NodeHandle& pnh) {
  SimLabOptions o;
  auto& cfg = o.lab;
  const int seed = pnh.param("seed", 1);
  o.fps = pnh.param("fps", o.fps);
  if (!(o.fps >= 1.0 && o.fps <= 30.0)) throw std::invalid_argument("~fps must be in [1, 30], got " + std::to_string(o.fps));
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
  o.map_frame = pnh.param<std::string>("map_frame", o.map_frame);
  o.base_frame = pnh.param<std::string>("base_frame", o.base_frame);
  o.cmd_vel_timeout_s = pnh.param("cmd_vel_timeout_s", o.cmd_vel_timeout_s);
  o.tick_rate_hz = pnh.param("tick_rate_hz", o.tick_rate_hz);
  if (!(o.tick_rate_hz > 0.0 && o.tick_rate_hz <= 1000.0)) throw std::invalid_argument("~tick_rate_hz must be in (0, 1000]");
  if (seed < 0) throw std::invalid_argument("~seed must be >= 0");
  o.seed = static_cast<uint64_t>(seed);
  cfg.stereo.enabled = pnh.param("stereo", true);
  cfg.stereo.supersampling = pnh.param("stereo_supersampling", 1);
  o.base_port = pnh.param("base_port", o.base_port);
  o.camera_info_dir = pnh.param<std::string>("camera_info_dir", "");
  o.truth_prefix = pnh.param<std::string>("truth_prefix", o.truth_prefix);
  // A camera that goes offline mid-run (its server closes, as an unplugged IP camera): for tests.
  const std::string drop = pnh.param<std::string>("drop_camera", "");
  o.drop_after_s = pnh.param("drop_after_s", o.drop_after_s);
  for (size_t i = 0; i < cfg.cameras.size(); ++i)
    if (cfg.cameras[i].name == drop) o.drop_camera = static_cast<int>(i);
  if (!drop.empty() && o.drop_camera < 0) throw std::invalid_argument("~drop_camera '" + drop + "' is not a camera of the lab");
  return o;
}

std::vector<geometry_msgs::TransformStamped> truth_camera_transforms(const sim::Lab& lab, const std::string& map_frame,
                                                                     const std::string& prefix) {
  std::vector<geometry_msgs::TransformStamped> tfs;
  for (int i = 0; i < lab.num_cameras(); ++i)
    tfs.push_back(to_transform_stamped_msg(lab.T_map_camera(i), ros::Time(), map_frame,
                                           prefix + lab.camera_name(i) + "_optical"));
  return tfs;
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

}  // namespace mcl::ros_glue
