// triangulator: fixes of a target (the robot's marker) from the detections of N fixed cameras.
// Subscribes <camera>/<observations_topic> and <camera>/camera_info for each camera in ~cameras,
// takes camera poses from tf (map -> <camera>_optical), synchronizes by stamp, triangulates with the
// core (mcl::geometry), publishes position, pose and, with tf base_link -> marker, base_pose.
#include "body_nodelet.hpp"
#include "multicam_localization/detect/fix_health.hpp"
#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/detect/observation_synchronizer.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/marker_offset.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/ros/param_checks.hpp"
#include "multicam_localization/ros/time_offset_params.hpp"
#include "multicam_localization/ros/triangulation_conversions.hpp"
#include "triangulator_params.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>
#include <tf2_ros/transform_listener.h>

#include <pluginlib/class_list_macros.hpp>

#include <map>
#include <optional>

namespace mcl::nodelets {

class Triangulator {
 public:
  Triangulator(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : listener_(tf_buffer_), updater_(nh, pnh, pnh.getNamespace()) {
    std::vector<std::string> cameras;
    pnh.getParam("cameras", cameras);
    if (cameras.empty())
      throw std::invalid_argument("~cameras is empty: list the camera namespaces, e.g. [cam1, cam2]");
    ros_glue::check_params_against_cfg<Config>(pnh);  // type and range of each cfg parameter, by name
    const std::string obs_topic = pnh.param<std::string>("observations_topic", "blobs");
    map_frame_ = pnh.param<std::string>("map_frame", "map");
    base_frame_ = pnh.param<std::string>("base_frame", "base_link");
    marker_frame_ = pnh.param<std::string>("marker_frame", "marker");
    selector_.class_name = pnh.param<std::string>("class_name", "");
    if (const int label = pnh.param("label", -1); label >= 0) selector_.label = label;
    sync_.emplace(static_cast<int>(cameras.size()), pnh.param("window_s", 0.03), pnh.param("max_delay_s", 0.15));
    // Free-running cameras: members of a group are moved to its instant (detect::ObservationSynchronizer),
    // their stamps first corrected by the offsets the localizer estimated (~time_offsets_file).
    detect::ObservationSynchronizer::Compensation compensation;
    pnh.param("motion_compensation", compensation.enabled, compensation.enabled);
    pnh.param("compensation_max_gap_s", compensation.max_gap_s, compensation.max_gap_s);
    sync_->set_compensation(compensation);
    const auto offsets = ros_glue::read_time_offset_params(pnh);
    for (size_t i = 0; i < cameras.size(); ++i)
      if (const auto it = offsets.find(cameras[i]); it != offsets.end())
        sync_->set_time_offset(static_cast<int>(i), it->second);
    // The tunables (cfg/Triangulator.cfg): the server loads ~gate_chi2 etc. and calls reconfigure()
    // once now; a bad start-up value stops the node, a bad later one is refused.
    server_.emplace(pnh);
    server_->setCallback([this](Config& c, uint32_t) { reconfigure(c); });
    if (!configured_) throw std::invalid_argument(last_error_);

    rig_.resize(cameras.size());
    have_info_.assign(cameras.size(), false);
    info_error_.assign(cameras.size(), "");
    health_.emplace(cameras, pnh.param("silent_camera_s", 2.0), ros::Time::now().toSec());
    asynchrony_.set_options({pnh.param("max_stamp_spread_s", 0.05), pnh.param("asynchrony_warn_fraction", 0.2),
                             pnh.param("asynchrony_window_fixes", 50)});
    for (size_t i = 0; i < cameras.size(); ++i) {
      rig_[i].view.name = cameras[i];
      rig_[i].frame_id = cameras[i] + "_optical";
      subs_.push_back(nh.subscribe<multicam_localization::Observations>(
          ros::names::append(cameras[i], obs_topic), 10, [this, i](const auto& m) { on_observations(i, *m); }));
      subs_.push_back(nh.subscribe<sensor_msgs::CameraInfo>(ros::names::append(cameras[i], "camera_info"), 1,
                                                            [this, i](const auto& m) { on_camera_info(i, *m); }));
    }
    position_pub_ = nh.advertise<geometry_msgs::PointStamped>("position", 10);
    pose_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("pose", 10);
    base_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("base_pose", 10);
    updater_.setHardwareID("triangulator");
    updater_.add("fixes", this, &Triangulator::diagnose);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  }

 private:
  using Config = multicam_localization::TriangulatorConfig;

  void reconfigure(const Config& c) {
    TriangulatorParams t;
    try {
      t = triangulator_params_from_config(c, options_);
    } catch (const std::invalid_argument& e) {
      last_error_ = e.what();
      ROS_ERROR_STREAM("triangulator: " << last_error_);
      return;
    }
    options_ = t.options;
    fixed_height_variance_ = t.fixed_height_variance_m2;
    marker_radius_m_ = t.marker_radius_m;
    height_gate_m_ = t.height_gate_m;
    sync_->set_timing(t.window_s, t.max_delay_s);  // the cfg's ranges keep these >= 0
    configured_ = true;
  }

  void on_camera_info(size_t i, const sensor_msgs::CameraInfo& msg) {
    try {
      rig_[i].calibration = ros_glue::from_camera_info_msg(msg);
      rig_[i].view.camera = rig_[i].calibration.pinhole();
      if (!msg.header.frame_id.empty()) rig_[i].frame_id = msg.header.frame_id;
      have_info_[i] = true;
      info_error_[i].clear();
    } catch (const std::exception& e) {
      ++bad_camera_info_;
      info_error_[i] = e.what();
      last_error_ = rig_[i].view.name + ": " + e.what();
    }
  }

  void on_observations(size_t i, const multicam_localization::Observations& msg) {
    health_->observed(i, ros::Time::now().toSec());
    if (!sync_->push(static_cast<int>(i), ros_glue::from_observations_msg(msg))) return;  // stale: counted
    for (const auto& group : sync_->pop_ready()) process(group);
  }

  bool refresh_pose(size_t i, const std::string& frame) {
    try {
      const auto tf = tf_buffer_.lookupTransform(map_frame_, frame, ros::Time(0));
      rig_[i].view.T_map_camera = ros_glue::from_transform_msg(tf.transform);
      return true;
    } catch (const tf2::TransformException&) {
      return false;
    }
  }

  void process(const detect::ObservationSynchronizer::Group& group) {
    ++groups_;
    auto sets = group.sets;
    std::vector<std::string> without_info, without_tf;  // the real cause when there is no fix
    for (size_t i = 0; i < sets.size(); ++i) {
      if (!sets[i]) continue;
      const std::string frame = sets[i]->frame_id.empty() ? rig_[i].frame_id : sets[i]->frame_id;
      if (!have_info_[i]) {
        without_info.push_back(rig_[i].view.name + (info_error_[i].empty() ? "" : " (" + info_error_[i] + ")"));
      } else if (!refresh_pose(i, frame)) {
        without_tf.push_back(frame);
      } else {
        continue;
      }
      ++unconfigured_;
      sets[i].reset();
    }
    // The robot is on the floor: its marker is at the height tf base_link -> marker gives, and a
    // point the cameras agree on elsewhere is another object of its colour (a person's jacket).
    geometry::TriangulationOptions options = options_;
    const std::optional<Eigen::Vector3d> offset = marker_offset();
    if (height_gate_m_ > 0.0 && offset) {
      options.expected_height_m = offset->z();
      options.height_gate_m = height_gate_m_;
    }
    const auto result =
        detect::fix_sphere_from_observation_sets(geometry::views_of(rig_), sets, selector_, options, marker_radius_m_);
    for (int c : result.rejected_cameras) ++rejected_[rig_[c].view.name];
    if (!result.ok) {
      ++failed_;
      if (result.off_height) ++off_height_;
      if (!result.rejected_cameras.empty()) asynchrony_.add_disagreement();
      last_error_ = detect::no_fix_reason(without_info, without_tf, map_frame_, result.error);
      ROS_DEBUG_STREAM_THROTTLE(5, last_error_);
      return;
    }
    ++fixes_;
    last_used_ = result.used_cameras.size();
    std::vector<double> used_stamps_s;
    // Compensated members stand at the group's instant: only members taken as they are can be out of step.
    for (int c : result.used_cameras) used_stamps_s.push_back(sets[c]->stamp_s);
    asynchrony_.add(used_stamps_s, options_.fixed_height_m.has_value(), result.chi2,
                    static_cast<int>(result.rejected_cameras.size()));
    const ros::Time stamp(group.stamp_s);
    position_pub_.publish(ros_glue::to_point_msg(result.position_map, stamp, map_frame_));
    pose_pub_.publish(ros_glue::to_position_pose_msg(result.position_map, result.covariance_m2, stamp, map_frame_,
                                                     fixed_height_variance_));
    // The base below the marker (geometry::base_below_marker), when tf has base_link -> marker.
    if (offset) {
      const auto base = geometry::base_below_marker(result.position_map, result.covariance_m2, *offset);
      base_pub_.publish(ros_glue::to_position_pose_msg(base.position_m, base.covariance_m2, stamp, map_frame_,
                                                       fixed_height_variance_));
    }
  }

  // tf base_link -> marker's translation; nullopt when no marker offset is configured.
  std::optional<Eigen::Vector3d> marker_offset() {
    try {
      const auto tf = tf_buffer_.lookupTransform(base_frame_, marker_frame_, ros::Time(0));
      return Eigen::Vector3d(tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z);
    } catch (const tf2::TransformException&) {
      return std::nullopt;
    }
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    using Level = detect::FixHealth::Level;
    const auto r = health_->report(ros::Time::now().toSec(), fixes_, groups_, last_error_);
    stat.summary(r.level == Level::kOk     ? diagnostic_msgs::DiagnosticStatus::OK
                 : r.level == Level::kWarn ? diagnostic_msgs::DiagnosticStatus::WARN
                                           : diagnostic_msgs::DiagnosticStatus::ERROR,
                 r.message);
    if (const std::string w = asynchrony_.warning(); !w.empty() && r.level != Level::kError) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, r.message + ", but " + w);
    }
    stat.add("fix rate (Hz)", r.rate_hz);
    stat.add("fixes", fixes_);
    stat.add("failed fixes", failed_);
    stat.add("synchronized groups", groups_);
    stat.add("cameras used in last fix", last_used_);
    stat.add("stale observations dropped", sync_->stale_count());
    stat.add("missing camera slots", sync_->missing_count());
    stat.add("members not motion-compensated (dropped)", sync_->uncompensated_count());
    stat.add("observations without camera_info or tf", unconfigured_);
    stat.add("bad camera_info messages", bad_camera_info_);
    stat.add("fixes away from the marker's height (dropped)", off_height_);
    stat.add("fixes over max_stamp_spread_s", asynchrony_.spread_fixes());
    stat.add("fixes with inconsistent rays", asynchrony_.inconsistent_fixes());
    stat.add("last stamp spread (s)", asynchrony_.last_spread_s());
    for (const auto& [name, n] : rejected_) stat.add("rejected as outlier: " + name, n);
    stat.add("cameras without observations", r.silent.empty() ? "none" : r.silent);
    stat.add("last error", last_error_);
  }

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener listener_;
  diagnostic_updater::Updater updater_;
  std::vector<ros::Subscriber> subs_;
  ros::Publisher position_pub_, pose_pub_, base_pub_;
  ros::Timer diag_timer_;
  std::string map_frame_, base_frame_, marker_frame_;
  geometry::TriangulationOptions options_;
  detect::TargetSelector selector_;
  double fixed_height_variance_ = 0;
  double marker_radius_m_ = 0;
  double height_gate_m_ = 0;
  bool configured_ = false;
  std::optional<dynamic_reconfigure::Server<Config>> server_;
  std::optional<detect::ObservationSynchronizer> sync_;
  std::vector<geometry::RigCamera> rig_;
  std::vector<bool> have_info_;
  std::vector<std::string> info_error_;  // why camera i's last camera_info was refused
  long groups_ = 0, fixes_ = 0, failed_ = 0, unconfigured_ = 0, bad_camera_info_ = 0, off_height_ = 0;
  size_t last_used_ = 0;
  std::optional<detect::FixHealth> health_;  // silent cameras, fix rate, diagnostics summary
  detect::AsynchronyMonitor asynchrony_;     // fixes of frames not taken together
  std::map<std::string, long> rejected_;
  std::string last_error_ = "none";
};

class TriangulatorNodelet : public BodyNodelet<Triangulator> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::TriangulatorNodelet, nodelet::Nodelet)
