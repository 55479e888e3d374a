// triangulator: fixes of a target (the robot's marker) from the detections of N fixed cameras.
// Subscribes <camera>/<observations_topic> and <camera>/camera_info for each camera in ~cameras,
// takes camera poses from tf (map -> <camera>_optical), synchronizes by stamp, triangulates with the
// core (mcl::geometry), publishes position, pose and, with tf base_link -> marker, base_pose.
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/ros/triangulation_conversions.hpp"

#include "multicam_localization/TriangulatorConfig.h"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>
#include <tf2_ros/transform_listener.h>

#include <map>
#include <optional>

namespace {

using namespace mcl;

class Triangulator {
 public:
  Triangulator(ros::NodeHandle& nh, ros::NodeHandle& pnh) : listener_(tf_buffer_) {
    std::vector<std::string> cameras;
    pnh.getParam("cameras", cameras);
    if (cameras.empty()) throw std::invalid_argument("~cameras is empty: list the camera namespaces, e.g. [cam1, cam2]");
    const std::string obs_topic = pnh.param<std::string>("observations_topic", "blobs");
    map_frame_ = pnh.param<std::string>("map_frame", "map");
    base_frame_ = pnh.param<std::string>("base_frame", "base_link");
    marker_frame_ = pnh.param<std::string>("marker_frame", "marker");
    selector_.class_name = pnh.param<std::string>("class_name", "");
    if (const int label = pnh.param("label", -1); label >= 0) selector_.label = label;
    sync_.emplace(static_cast<int>(cameras.size()), pnh.param("window_s", 0.03), pnh.param("max_delay_s", 0.15));
    // The tunables (cfg/Triangulator.cfg): the server loads ~gate_chi2 etc. and calls reconfigure()
    // once now; a bad start-up value stops the node, a bad later one is refused.
    server_.emplace(pnh);
    server_->setCallback([this](Config& c, uint32_t) { reconfigure(c); });
    if (!configured_) throw std::invalid_argument(last_error_);

    rig_.resize(cameras.size());
    have_info_.assign(cameras.size(), false);
    last_seen_.assign(cameras.size(), ros::Time());
    silent_after_s_ = pnh.param("silent_camera_s", 2.0);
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
    last_diag_ = ros::Time::now();
    updater_.setHardwareID("triangulator");
    updater_.add("fixes", this, &Triangulator::diagnose);
    diag_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  }

 private:
  using Config = multicam_localization::TriangulatorConfig;

  void reconfigure(const Config& c) {
    if (c.subset != "all" && c.subset != "best-pair") {
      last_error_ = "~subset must be 'all' or 'best-pair', got '" + c.subset + "': previous settings kept";
      ROS_ERROR_STREAM("triangulator: " << last_error_);
      return;
    }
    geometry::TriangulationOptions o = options_;
    o.min_cameras = c.min_cameras;
    o.gate_chi2 = c.gate_chi2;
    o.max_reprojection_error_px = c.max_reprojection_error_px;
    o.default_pixel_sigma_px = c.default_pixel_sigma_px;
    o.ransac = c.ransac;
    o.use_pose_covariance = c.use_pose_covariance;
    o.subset = c.subset == "best-pair" ? geometry::SubsetPolicy::BestPredictedPair : geometry::SubsetPolicy::AllWeighted;
    o.fixed_height_m.reset();
    if (c.fixed_height) o.fixed_height_m = c.fixed_height_m;
    options_ = o;
    fixed_height_variance_ = c.fixed_height_sigma_m * c.fixed_height_sigma_m;
    marker_radius_m_ = c.marker_radius_m;
    sync_->set_timing(c.window_s, c.max_delay_s);  // the cfg's ranges keep these >= 0
    configured_ = true;
  }

  void on_camera_info(size_t i, const sensor_msgs::CameraInfo& msg) {
    try {
      rig_[i].calibration = ros_glue::from_camera_info_msg(msg);
      rig_[i].view.camera = rig_[i].calibration.pinhole();
      if (!msg.header.frame_id.empty()) rig_[i].frame_id = msg.header.frame_id;
      have_info_[i] = true;
    } catch (const std::exception& e) {
      ++bad_camera_info_;
      last_error_ = rig_[i].view.name + ": " + e.what();
    }
  }

  void on_observations(size_t i, const multicam_localization::Observations& msg) {
    last_seen_[i] = ros::Time::now();
    if (!sync_->push(static_cast<int>(i), ros_glue::from_observations_msg(msg))) return;  // stale: counted
    for (const auto& group : sync_->pop_ready()) process(group);
  }

  bool refresh_pose(size_t i, const std::string& frame) {
    try {
      const auto tf = tf_buffer_.lookupTransform(map_frame_, frame, ros::Time(0));
      rig_[i].view.T_map_camera = ros_glue::from_transform_msg(tf.transform);
      return true;
    } catch (const tf2::TransformException& e) {
      last_error_ = "no tf " + map_frame_ + " -> " + frame + ": " + e.what();
      return false;
    }
  }

  void process(const geometry::ObservationSynchronizer::Group& group) {
    ++groups_;
    auto sets = group.sets;
    for (size_t i = 0; i < sets.size(); ++i) {
      if (!sets[i]) continue;
      const std::string frame = sets[i]->frame_id.empty() ? rig_[i].frame_id : sets[i]->frame_id;
      if (!have_info_[i] || !refresh_pose(i, frame)) {
        if (!have_info_[i]) last_error_ = rig_[i].view.name + ": no camera_info received yet";
        ++unconfigured_;
        sets[i].reset();
      }
    }
    const auto result = geometry::fix_sphere_from_observation_sets(geometry::views_of(rig_), sets, selector_, options_,
                                                                   marker_radius_m_);
    for (int c : result.rejected_cameras) ++rejected_[rig_[c].view.name];
    if (!result.ok) {
      ++failed_;
      last_error_ = "no fix: " + result.error;
      ROS_DEBUG_STREAM_THROTTLE(5, last_error_);
      return;
    }
    ++fixes_;
    last_used_ = result.used_cameras.size();
    const ros::Time stamp(group.stamp_s);
    position_pub_.publish(ros_glue::to_point_msg(result.position_map, stamp, map_frame_));
    pose_pub_.publish(ros_glue::to_position_pose_msg(result.position_map, result.covariance_m2, stamp, map_frame_,
                                                     fixed_height_variance_));
    publish_base(result, stamp);
  }

  // The base is below the marker: with the robot upright, base = marker - t_base_marker rotated by
  // the unknown yaw. The vertical part is exact; a horizontal offset r adds r^2/2 variance per axis
  // (uniform yaw) to x and y.
  void publish_base(const geometry::TriangulationResult& result, const ros::Time& stamp) {
    geometry_msgs::TransformStamped tf;
    try {
      tf = tf_buffer_.lookupTransform(base_frame_, marker_frame_, ros::Time(0));
    } catch (const tf2::TransformException&) {
      return;  // no marker offset configured: only the marker's position
    }
    const Eigen::Vector3d t(tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z);
    Eigen::Matrix3d C = result.covariance_m2;
    const double r2 = t.head<2>().squaredNorm();
    C(0, 0) += r2 / 2;
    C(1, 1) += r2 / 2;
    base_pub_.publish(ros_glue::to_position_pose_msg(result.position_map - Eigen::Vector3d(0, 0, t.z()), C, stamp,
                                                     map_frame_, fixed_height_variance_));
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    const double dt = (ros::Time::now() - last_diag_).toSec();
    const double rate = dt > 0 ? (fixes_ - fixes_at_diag_) / dt : 0.0;
    // Cameras whose detector went quiet (camera offline, detector dead): name them.
    std::string silent;
    for (size_t i = 0; i < rig_.size(); ++i)
      if (last_seen_[i].isZero() || (ros::Time::now() - last_seen_[i]).toSec() > silent_after_s_)
        silent += (silent.empty() ? "" : ", ") + rig_[i].view.name;
    if (fixes_ > fixes_at_diag_ && !silent.empty()) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "fixing at " + std::to_string(rate) +
                                                                " Hz without " + silent + " (no observations)");
    } else if (fixes_ > fixes_at_diag_) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "fixing at " + std::to_string(rate) + " Hz");
    } else if (groups_ > groups_at_diag_) {
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_error_);
    } else {
      stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "no detections received from any camera");
    }
    fixes_at_diag_ = fixes_;
    groups_at_diag_ = groups_;
    last_diag_ = ros::Time::now();
    stat.add("fix rate (Hz)", rate);
    stat.add("fixes", fixes_);
    stat.add("failed fixes", failed_);
    stat.add("synchronized groups", groups_);
    stat.add("cameras used in last fix", last_used_);
    stat.add("stale observations dropped", sync_->stale_count());
    stat.add("missing camera slots", sync_->missing_count());
    stat.add("observations without camera_info or tf", unconfigured_);
    stat.add("bad camera_info messages", bad_camera_info_);
    for (const auto& [name, n] : rejected_) stat.add("rejected as outlier: " + name, n);
    stat.add("cameras without observations", silent.empty() ? "none" : silent);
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
  geometry::TargetSelector selector_;
  double fixed_height_variance_ = 0;
  double marker_radius_m_ = 0;
  bool configured_ = false;
  std::optional<dynamic_reconfigure::Server<Config>> server_;
  std::optional<geometry::ObservationSynchronizer> sync_;
  std::vector<geometry::RigCamera> rig_;
  std::vector<bool> have_info_;
  long groups_ = 0, fixes_ = 0, failed_ = 0, unconfigured_ = 0, bad_camera_info_ = 0;
  long fixes_at_diag_ = 0, groups_at_diag_ = 0;
  size_t last_used_ = 0;
  ros::Time last_diag_;
  std::vector<ros::Time> last_seen_;  // per camera: newest observations received
  double silent_after_s_ = 2.0;
  std::map<std::string, long> rejected_;
  std::string last_error_ = "none";
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "triangulator");
  ros::NodeHandle nh, pnh("~");
  try {
    Triangulator node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("triangulator: " << e.what());
    return 1;
  }
  return 0;
}
