// sim_lab: the simulated lab as a ROS node. Serves every camera as MJPEG over HTTP on 127.0.0.1
// (mcl::ingest::MjpegServer), publishes wheel_ticks, ground_truth/pose, ground_truth/marker, the
// true camera poses as static tf under truth/ (and truth/base_link), follows cmd_vel, and writes the
// true camera_info files, and the robot's forward stereo pair under stereo/ (SimStereoPublisher:
// ~stereo, ~stereo_rate_hz, ~stereo_supersampling). Time is ROS time, so use_sim_time works: sim time = now - start.
#include "multicam_localization/WheelTicks.h"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"
#include "multicam_localization/ros/sim_stereo_publisher.hpp"
#include "multicam_localization/sim/lab.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

namespace {

geometry_msgs::Transform to_msg(const Eigen::Isometry3d& T) {
  geometry_msgs::Transform m;
  const Eigen::Quaterniond q(T.linear());
  m.translation.x = T.translation().x();
  m.translation.y = T.translation().y();
  m.translation.z = T.translation().z();
  m.rotation.x = q.x();
  m.rotation.y = q.y();
  m.rotation.z = q.z();
  m.rotation.w = q.w();
  return m;
}

class SimLabNode {
 public:
  SimLabNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : updater_(nh, pnh) {
    auto cfg = mcl::sim::LabConfig::default_lab();
    const int seed = pnh.param("seed", 1);
    fps_ = pnh.param("fps", 10.0);
    if (!(fps_ >= 1.0 && fps_ <= 30.0)) throw std::invalid_argument("~fps must be in [1, 30], got " + std::to_string(fps_));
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
    map_frame_ = pnh.param<std::string>("map_frame", "map");
    base_frame_ = pnh.param<std::string>("base_frame", "base_link");
    cmd_timeout_s_ = pnh.param("cmd_vel_timeout_s", 0.5);
    const double tick_rate = pnh.param("tick_rate_hz", 50.0);
    if (!(tick_rate > 0.0 && tick_rate <= 1000.0)) throw std::invalid_argument("~tick_rate_hz must be in (0, 1000]");
    if (seed < 0) throw std::invalid_argument("~seed must be >= 0");
    cfg.stereo.enabled = pnh.param("stereo", true);
    cfg.stereo.supersampling = pnh.param("stereo_supersampling", 1);
    lab_ = std::make_unique<mcl::sim::Lab>(cfg, static_cast<uint64_t>(seed));

    const int base_port = pnh.param("base_port", 0);
    const std::string info_dir = pnh.param<std::string>("camera_info_dir", "");
    const std::string prefix = pnh.param<std::string>("truth_prefix", "truth/");
    if (!info_dir.empty()) std::filesystem::create_directories(info_dir);
    std::vector<geometry_msgs::TransformStamped> statics;
    for (int i = 0; i < lab_->num_cameras(); ++i) {
      const std::string& name = lab_->camera_name(i);
      mcl::ingest::MjpegServerOptions opt;
      opt.port = base_port > 0 ? base_port + i : 0;
      servers_.push_back(std::make_unique<mcl::ingest::MjpegServer>(opt));
      pnh.setParam(name + "/port", servers_.back()->port());
      pnh.setParam(name + "/url", servers_.back()->stream_url());
      ROS_INFO("sim_lab: %s streams at %s", name.c_str(), servers_.back()->stream_url().c_str());
      if (!info_dir.empty()) mcl::camera::write_camera_info_file(info_dir + "/" + name + ".yaml", lab_->calibration(i));
      geometry_msgs::TransformStamped tf;
      tf.header.frame_id = map_frame_;
      tf.child_frame_id = prefix + name + "_optical";
      tf.transform = to_msg(lab_->T_map_camera(i));
      statics.push_back(tf);
    }
    // A camera that goes offline mid-run (its server closes, as an unplugged IP camera): for tests.
    const std::string drop = pnh.param<std::string>("drop_camera", "");
    drop_after_s_ = pnh.param("drop_after_s", 0.0);
    for (int i = 0; i < lab_->num_cameras(); ++i)
      if (lab_->camera_name(i) == drop) drop_index_ = i;
    if (!drop.empty() && drop_index_ < 0) throw std::invalid_argument("~drop_camera '" + drop + "' is not a camera of the lab");
    ros::Time::waitForValid();
    start_ = ros::Time::now();
    for (auto& tf : statics) tf.header.stamp = start_;
    if (cfg.stereo.enabled) {
      stereo_ = std::make_unique<mcl::ros_glue::SimStereoPublisher>(nh, pnh, *lab_, start_, base_frame_, updater_);
      statics.insert(statics.end(), stereo_->static_transforms().begin(), stereo_->static_transforms().end());
    }
    static_tf_.sendTransform(statics);
    truth_base_frame_ = prefix + base_frame_;

    ticks_pub_ = nh.advertise<multicam_localization::WheelTicks>("wheel_ticks", 50);
    pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>("ground_truth/pose", 10);
    marker_pub_ = nh.advertise<geometry_msgs::PointStamped>("ground_truth/marker", 10);
    cmd_sub_ = nh.subscribe("cmd_vel", 10, &SimLabNode::on_cmd_vel, this);
    tick_timer_ = nh.createTimer(ros::Duration(1.0 / tick_rate), &SimLabNode::on_tick, this);
    updater_.setHardwareID("sim_lab");
    updater_.add("render", this, &SimLabNode::diagnose);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
    render_thread_ = std::thread([this] { render_loop(); });
  }

  ~SimLabNode() {
    stereo_.reset();
    running_ = false;
    if (render_thread_.joinable()) render_thread_.join();
  }

 private:
  double sim_time(const ros::Time& now) const { return std::max(0.0, (now - start_).toSec()); }

  // Renders every camera once per frame period (ROS time: follows /clock under use_sim_time) and
  // hands the JPEGs to the servers, stamped with the frame's ROS time (X-Timestamp).
  void render_loop() {
    ros::Rate rate(fps_);
    while (running_ && ros::ok()) {
      const ros::Time stamp = ros::Time::now();
      const double t = sim_time(stamp);
      const auto t0 = std::chrono::steady_clock::now();
      try {
        for (int i = 0; i < lab_->num_cameras(); ++i) {
          auto& server = *servers_[static_cast<size_t>(i)];
          if (i == drop_index_ && t >= drop_after_s_) {
            if (server.running()) ROS_WARN("sim_lab: %s goes offline (drop_camera)", lab_->camera_name(i).c_str());
            if (server.running()) server.stop();
            continue;
          }
          server.publish(lab_->render_jpeg(i, t), stamp.toSec());
        }
        ++frames_;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        last_error_ = e.what();
      }
      render_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      rate.sleep();
    }
  }

  void on_cmd_vel(const geometry_msgs::Twist& msg) {
    const ros::Time now = ros::Time::now();
    try {
      lab_->robot().command_velocity(sim_time(now), msg.linear.x, msg.angular.z);
      last_cmd_ = now;
      stopped_ = false;
    } catch (const std::exception& e) {
      ROS_WARN_THROTTLE(5.0, "sim_lab: cmd_vel ignored: %s", e.what());
      std::lock_guard<std::mutex> lock(diag_mutex_);
      last_error_ = e.what();
    }
  }

  void on_tick(const ros::TimerEvent&) {
    const ros::Time now = ros::Time::now();
    const double t = sim_time(now);
    if (!last_cmd_.isZero() && !stopped_ && (now - last_cmd_).toSec() > cmd_timeout_s_) {
      lab_->robot().command_velocity(t, 0.0, 0.0);  // cmd_vel went quiet: stop (do not resume the script)
      stopped_ = true;
    }
    const auto ticks = lab_->wheel_ticks(t);
    multicam_localization::WheelTicks tm;
    tm.header.stamp = now;
    tm.header.frame_id = base_frame_;
    tm.left = ticks.left;
    tm.right = ticks.right;
    ticks_pub_.publish(tm);
    const auto tr = to_msg(lab_->T_map_base(t));
    geometry_msgs::PoseStamped pose;
    pose.header.stamp = now;
    pose.header.frame_id = map_frame_;
    pose.pose.position.x = tr.translation.x;
    pose.pose.position.y = tr.translation.y;
    pose.pose.position.z = tr.translation.z;
    pose.pose.orientation = tr.rotation;
    pose_pub_.publish(pose);
    geometry_msgs::PointStamped marker;
    marker.header = pose.header;
    const Eigen::Vector3d m = lab_->marker_position(t);
    marker.point.x = m.x();
    marker.point.y = m.y();
    marker.point.z = m.z();
    marker_pub_.publish(marker);
    geometry_msgs::TransformStamped tf;
    tf.header = pose.header;
    tf.child_frame_id = truth_base_frame_;
    tf.transform = tr;
    tf_.sendTransform(tf);
    ++ticks_published_;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    std::lock_guard<std::mutex> lock(diag_mutex_);
    const double ms = render_ms_;
    if (!last_error_.empty()) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "last error: " + last_error_);
    } else if (ms > 1000.0 / fps_) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "rendering is slower than the frame rate");
    } else {
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "serving");
    }
    stat.add("frames rendered (per camera)", frames_.load());
    stat.add("render+encode ms (all cameras)", ms);
    stat.add("fps", fps_);
    stat.add("ticks published", ticks_published_);
    stat.add("driven by", lab_->robot().commanded() ? "cmd_vel" : "script");
    for (size_t i = 0; i < servers_.size(); ++i) {
      stat.add(lab_->camera_name(static_cast<int>(i)) + " streaming clients", servers_[i]->stats().clients_streaming);
    }
  }

  std::unique_ptr<mcl::sim::Lab> lab_;
  std::vector<std::unique_ptr<mcl::ingest::MjpegServer>> servers_;
  std::unique_ptr<mcl::ros_glue::SimStereoPublisher> stereo_;
  double fps_ = 10.0, cmd_timeout_s_ = 0.5;
  std::string map_frame_, base_frame_, truth_base_frame_;
  ros::Time start_, last_cmd_;
  bool stopped_ = false;
  ros::Publisher ticks_pub_, pose_pub_, marker_pub_;
  ros::Subscriber cmd_sub_;
  ros::Timer tick_timer_, diag_timer_;
  tf2_ros::TransformBroadcaster tf_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
  diagnostic_updater::Updater updater_;
  std::mutex diag_mutex_;
  std::string last_error_;
  std::atomic<double> render_ms_{0.0};
  std::atomic<uint64_t> frames_{0};
  int drop_index_ = -1;
  double drop_after_s_ = 0.0;
  uint64_t ticks_published_ = 0;
  std::atomic<bool> running_{true};
  std::thread render_thread_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "sim_lab");
  ros::NodeHandle nh, pnh("~");
  try {
    SimLabNode node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("sim_lab: %s", e.what());
    return 1;
  }
  return 0;
}
