// sim_lab: the simulated lab as a ROS node. Serves every camera as MJPEG over HTTP on 127.0.0.1
// (ingest::MjpegServer), publishes wheel_ticks, ground_truth/pose, ground_truth/marker, the
// true camera poses as static tf under truth/ (and truth/base_link), each frame's true exposure on
// ~<camera>/frame_truth (SimFrameTruth), follows cmd_vel, and writes the true camera_info files, and
// the robot's forward stereo pair under stereo/ (SimStereoPublisher: ~stereo, ~stereo_rate_hz,
// ~stereo_supersampling). Cameras follow the lab's timing model (~timing: free-running or
// synchronized). Time is ROS time, so use_sim_time works: sim time = now - start.
#include "body_nodelet.hpp"
#include "multicam_localization/WheelTicks.h"
#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/ingest/mjpeg_server.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/ros/triangulation_conversions.hpp"
#include "multicam_localization/sim/command_watchdog.hpp"
#include "multicam_localization/sim/lab.hpp"
#include "multicam_localization/sim/waved_board.hpp"
#include "sim_lab_params.hpp"
#include "sim_stereo_publisher.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <pluginlib/class_list_macros.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

namespace mcl::nodelets {

class SimLab {
 public:
  SimLab(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : opt_(sim_lab_options_from_params(pnh)),
        watchdog_(opt_.cmd_vel_timeout_s),
        updater_(nh, pnh, pnh.getNamespace()) {
    lab_ = std::make_unique<sim::Lab>(opt_.lab, opt_.seed);
    // ~waved_board: a person waving a calibration board (rig target spec; "" = none).
    if (const auto board = pnh.param<std::string>("waved_board", ""); !board.empty()) {
      sim::WavedBoardParams bc;
      if (board != "default") bc.target = board;
      board_ = std::make_unique<sim::WavedBoard>(*lab_, bc);
    }
    const std::string& info_dir = opt_.camera_info_dir;
    if (!info_dir.empty()) std::filesystem::create_directories(info_dir);
    for (int i = 0; i < lab_->num_cameras(); ++i) {
      const std::string& name = lab_->camera_name(i);
      ingest::MjpegServerOptions opt;
      opt.port = opt_.base_port > 0 ? opt_.base_port + i : 0;
      servers_.push_back(std::make_unique<ingest::MjpegServer>(opt));
      pnh.setParam(name + "/port", servers_.back()->port());
      pnh.setParam(name + "/url", servers_.back()->stream_url());
      ROS_INFO("sim_lab: %s streams at %s", name.c_str(), servers_.back()->stream_url().c_str());
      if (!info_dir.empty()) camera::write_camera_info_file(info_dir + "/" + name + ".yaml", lab_->calibration(i));
    }
    auto statics = truth_camera_transforms(*lab_, opt_.map_frame, opt_.truth_prefix);
    ros::Time::waitForValid();
    start_ = ros::Time::now();
    for (auto& tf : statics) tf.header.stamp = start_;
    if (opt_.lab.stereo.enabled) {
      stereo_ = std::make_unique<SimStereoPublisher>(nh, pnh, *lab_, start_, opt_.base_frame, updater_);
      statics.insert(statics.end(), stereo_->static_transforms().begin(), stereo_->static_transforms().end());
    }
    static_tf_.sendTransform(statics);
    truth_base_frame_ = opt_.truth_prefix + opt_.base_frame;

    ticks_pub_ = nh.advertise<multicam_localization::WheelTicks>("wheel_ticks", 50);
    pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>("ground_truth/pose", 10);
    marker_pub_ = nh.advertise<geometry_msgs::PointStamped>("ground_truth/marker", 10);
    cmd_sub_ = nh.subscribe("cmd_vel", 10, &SimLab::on_cmd_vel, this);
    for (int i = 0; i < lab_->num_cameras(); ++i)
      truth_pubs_.push_back(
          pnh.advertise<multicam_localization::SimFrameTruth>(lab_->camera_name(i) + "/frame_truth", 50));
    set_timing_params(pnh, *lab_);
    tick_timer_ = nh.createTimer(ros::Duration(1.0 / opt_.tick_rate_hz), &SimLab::on_tick, this);
    updater_.setHardwareID("sim_lab");
    updater_.add("render", this, &SimLab::diagnose);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
    for (int i = 0; i < lab_->num_cameras(); ++i) camera_threads_.emplace_back([this, i] { camera_loop(i); });
  }

  ~SimLab() {
    stereo_.reset();
    running_ = false;
    for (auto& t : camera_threads_)
      if (t.joinable()) t.join();
  }

 private:
  double sim_time(const ros::Time& now) const { return std::max(0.0, (now - start_).toSec()); }

  // One thread per camera, as each real camera runs on its own: it exposes at its own instants (lab
  // timing: phase, period), renders the frame at its exposure time and hands it to its server when it
  // arrives (exposure + latency), stamped with the camera's own clock (X-Timestamp) or unstamped;
  // dropped frames never reach the server. ROS time throughout (follows /clock under use_sim_time).
  // A loaded machine slows every camera alike (the threads share the cores).
  void camera_loop(int c) {
    const sim::CameraTiming& timing = lab_->camera_timing()[static_cast<size_t>(c)];
    auto& server = *servers_[static_cast<size_t>(c)];
    const std::string& name = lab_->camera_name(c);
    // Sleeps until sim time t_s; false once the node stops.
    auto sleep_until = [this](double t_s) {
      for (double now = sim_time(ros::Time::now()); now < t_s; now = sim_time(ros::Time::now())) {
        if (!running_ || !ros::ok()) return false;
        ros::Duration(std::min(t_s - now, 0.05)).sleep();
      }
      return running_ && ros::ok();
    };
    int64_t index = sim::first_frame_at_or_after(timing, sim_time(ros::Time::now()));
    while (sleep_until(lab_->frame_event(c, index).exposure_s)) {
      const sim::FrameEvent e = lab_->frame_event(c, index);
      const double t = sim_time(ros::Time::now());
      // Rendering lags (a loaded machine, a clock jump): once a frame could only arrive more than
      // three periods late, resume at the present instead of adding latency the timing model does
      // not have. A render that overran one period (four cameras rendering at once on two cores)
      // is published late instead: its stamp is still its exposure, and no frame is lost.
      if (t - e.arrival_s > 3.0 * timing.period_s()) {
        const int64_t resume = sim::first_frame_at_or_after(timing, t);
        frames_skipped_ += static_cast<uint64_t>(resume - index);
        index = resume;
        continue;
      }
      ++index;
      if (c == opt_.drop_camera && e.exposure_s >= opt_.drop_after_s) {
        ROS_WARN("sim_lab: %s goes offline (drop_camera)", name.c_str());
        server.stop();
        return;
      }
      try {
        if (e.dropped) {
          ++frames_dropped_;
          truth_pubs_[static_cast<size_t>(c)].publish(to_frame_truth_msg(e, start_, name, ros::Time::now()));
          continue;
        }
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<uint8_t> jpeg;
        if (board_) {
          cv::Mat img = lab_->render(c, e.exposure_s);
          board_->draw(c, e.exposure_s, img);
          jpeg = lab_->encode_jpeg(img);
        } else {
          jpeg = lab_->render_jpeg(c, e.exposure_s);
        }
        render_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        ++frames_;
        if (!sleep_until(e.arrival_s)) return;
        const ros::Time published = ros::Time::now();
        server.publish(jpeg, e.camera_stamp_s ? start_.toSec() + *e.camera_stamp_s : ingest::kNoTimestamp);
        truth_pubs_[static_cast<size_t>(c)].publish(to_frame_truth_msg(e, start_, name, published));
      } catch (const std::exception& ex) {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        last_error_ = ex.what();
      }
    }
  }

  void on_cmd_vel(const geometry_msgs::Twist& msg) {
    const ros::Time now = ros::Time::now();
    try {
      lab_->robot().command_velocity(sim_time(now), msg.linear.x, msg.angular.z);
      watchdog_.commanded(now.toSec());
    } catch (const std::exception& e) {
      ROS_WARN_THROTTLE(5.0, "sim_lab: cmd_vel ignored: %s", e.what());
      std::lock_guard<std::mutex> lock(diag_mutex_);
      last_error_ = e.what();
    }
  }

  void on_tick(const ros::TimerEvent&) {
    const ros::Time now = ros::Time::now();
    const double t = sim_time(now);
    // cmd_vel went quiet: stop (do not resume the script)
    if (watchdog_.should_stop(now.toSec())) lab_->robot().command_velocity(t, 0.0, 0.0);
    const auto ticks = lab_->wheel_ticks(t);
    multicam_localization::WheelTicks tm;
    tm.header.stamp = now;
    tm.header.frame_id = opt_.base_frame;
    tm.left = ticks.left;
    tm.right = ticks.right;
    ticks_pub_.publish(tm);
    // The truth as tf (map -> truth/base_link) and as the same pose on ground_truth/pose.
    const auto tf = ros_glue::to_transform_stamped_msg(lab_->T_map_base(t), now, opt_.map_frame, truth_base_frame_);
    pose_pub_.publish(to_pose_stamped_msg(tf));
    marker_pub_.publish(ros_glue::to_point_msg(lab_->marker_position(t), now, opt_.map_frame));
    tf_.sendTransform(tf);
    ++ticks_published_;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    std::lock_guard<std::mutex> lock(diag_mutex_);
    const double ms = render_ms_;
    if (!last_error_.empty()) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "last error: " + last_error_);
    } else if (ms > 1000.0 / opt_.fps || frames_skipped_ > 0) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "rendering is slower than the frame rate");
    } else {
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "serving");
    }
    stat.add("frames rendered (all cameras)", frames_.load());
    stat.add("frames dropped in transport (timing model)", frames_dropped_.load());
    stat.add("frames skipped (rendering fell behind)", frames_skipped_.load());
    stat.add("render+encode ms (one frame)", ms);
    stat.add("timing", sim::name_of(lab_->config().timing));
    stat.add("fps", opt_.fps);
    stat.add("ticks published", ticks_published_);
    stat.add("driven by", lab_->robot().commanded() ? "cmd_vel" : "script");
    for (size_t i = 0; i < servers_.size(); ++i) {
      stat.add(lab_->camera_name(static_cast<int>(i)) + " streaming clients", servers_[i]->stats().clients_streaming);
    }
  }

  const SimLabOptions opt_;
  sim::CommandWatchdog watchdog_;
  std::unique_ptr<sim::Lab> lab_;
  std::unique_ptr<sim::WavedBoard> board_;
  std::vector<std::unique_ptr<ingest::MjpegServer>> servers_;
  std::unique_ptr<SimStereoPublisher> stereo_;
  std::string truth_base_frame_;
  ros::Time start_;
  ros::Publisher ticks_pub_, pose_pub_, marker_pub_;
  std::vector<ros::Publisher> truth_pubs_;  // ~<camera>/frame_truth
  ros::Subscriber cmd_sub_;
  ros::Timer tick_timer_, diag_timer_;
  tf2_ros::TransformBroadcaster tf_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
  diagnostic_updater::Updater updater_;
  std::mutex diag_mutex_;
  std::string last_error_;
  std::atomic<double> render_ms_{0.0};
  std::atomic<uint64_t> frames_{0}, frames_dropped_{0}, frames_skipped_{0};
  uint64_t ticks_published_ = 0;
  std::atomic<bool> running_{true};
  std::vector<std::thread> camera_threads_;
};

class SimLabNodelet : public BodyNodelet<SimLab> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::SimLabNodelet, nodelet::Nodelet)
