#include "rig_calibration.hpp"

#include "multicam_localization/RigCalibrationProgress.h"
#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <cv_bridge/cv_bridge.h>

#include <algorithm>
#include <sstream>

namespace mcl::nodelets {

RigCalibrationOptions rig_calibration_options_from_params(const ros::NodeHandle& pnh,
                                                          const ExtrinsicCalibratorOptions& base) {
  RigCalibrationOptions o;
  o.cameras = base.cameras;
  o.extrinsics_file = base.extrinsics_file;
  o.reference_file = base.reference_file;
  o.tags_file = base.tags_file;
  o.inputs = base.inputs;
  o.target = pnh.param<std::string>("rig_target", "charuco:7x5:0.1:0.075:DICT_4X4_250");
  o.sync_window_s = pnh.param("rig_sync_window_s", o.sync_window_s);
  o.max_rate_hz = pnh.param("rig_max_rate_hz", o.max_rate_hz);
  o.anchor = pnh.param("rig_anchor", o.anchor);
  o.anchor_camera = pnh.param<std::string>("rig_anchor_camera", o.cameras.empty() ? "" : o.cameras.front());
  o.calibrate_intrinsics = pnh.param("rig_calibrate_intrinsics", o.calibrate_intrinsics);
  try {
    calib::TargetSpec::parse(o.target);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("~rig_target: ") + e.what());
  }
  if (!(o.sync_window_s > 0)) throw std::invalid_argument("~rig_sync_window_s must be positive (seconds)");
  if (!(o.max_rate_hz > 0)) throw std::invalid_argument("~rig_max_rate_hz must be positive");
  if (o.anchor && !o.cameras.empty() &&
      std::find(o.cameras.begin(), o.cameras.end(), o.anchor_camera) == o.cameras.end())
    throw std::invalid_argument("~rig_anchor_camera '" + o.anchor_camera + "' is not one of ~cameras");
  return o;
}

RigCalibrationService::RigCalibrationService(ros::NodeHandle& nh, ros::NodeHandle& pnh, RigCalibrationOptions options,
                                             tf2_ros::StaticTransformBroadcaster& broadcaster)
    : nh_(nh), opt_(std::move(options)), broadcaster_(broadcaster) {
  const size_t n = opt_.cameras.size();
  infos_.resize(n);
  latest_.resize(n);
  last_searched_.resize(n);
  for (size_t i = 0; i < n; ++i)
    info_subs_.push_back(nh_.subscribe<sensor_msgs::CameraInfo>(opt_.cameras[i] + "/camera_info", 1,
                                                                [this, i](const sensor_msgs::CameraInfoConstPtr& m) {
                                                                  std::lock_guard<std::mutex> lock(mutex_);
                                                                  infos_[i] = m;
                                                                }));
  service_ = pnh.advertiseService("calibrate_rig", &RigCalibrationService::on_service, this);
  progress_pub_ = pnh.advertise<multicam_localization::RigCalibrationProgress>("progress", 1, true);
  timer_ = nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { publish_progress(); });
}

void RigCalibrationService::on_image(size_t camera, const sensor_msgs::ImageConstPtr& msg) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_[camera] = msg;
    if (!collector_) return;
    // Searched at most max_rate_hz per camera: detection is the costly part.
    if (!last_searched_[camera].isZero() &&
        (msg->header.stamp - last_searched_[camera]).toSec() < 1.0 / opt_.max_rate_hz)
      return;
    last_searched_[camera] = msg->header.stamp;
  }
  try {
    const cv::Mat img = cv_bridge::toCvShare(msg, msg->encoding == "mono8" ? "mono8" : "bgr8")->image;
    std::lock_guard<std::mutex> lock(mutex_);
    if (collector_) collector_->add_frame(static_cast<int>(camera), msg->header.stamp.toSec(), img);
  } catch (const std::exception& e) {
    ROS_WARN_THROTTLE(5.0, "extrinsic_calibrator: rig: %s: frame dropped: %s", opt_.cameras[camera].c_str(), e.what());
  }
}

void RigCalibrationService::publish_progress() {
  multicam_localization::RigCalibrationProgress p;
  p.header.stamp = ros::Time::now();
  std::lock_guard<std::mutex> lock(mutex_);
  p.collecting = static_cast<bool>(collector_);
  p.cameras = opt_.cameras;
  if (collector_) {
    p.elapsed_s = (ros::Time::now() - started_).toSec();
    const auto pr = collector_->progress();
    p.views = pr.views;
    p.coverage = pr.coverage;
    for (const auto& [pair, count] : pr.linked) p.linked_pairs.push_back(pair), p.linked_instants.push_back(count);
  }
  progress_pub_.publish(p);
}

bool RigCalibrationService::fail(multicam_localization::CalibrateRig::Response& res, const std::string& message) {
  res.success = false;
  res.message = message;
  ROS_WARN("extrinsic_calibrator: rig: %s", message.c_str());
  return true;
}

bool RigCalibrationService::on_service(multicam_localization::CalibrateRig::Request& req,
                                       multicam_localization::CalibrateRig::Response& res) {
  if (req.command == "start") return start(res);
  if (req.command == "cancel") {
    std::lock_guard<std::mutex> lock(mutex_);
    collector_.reset();
    image_subs_.clear();
    res.success = true;
    res.message = "cancelled; nothing published or saved";
    return true;
  }
  if (req.command == "stop") return stop(res);
  return fail(res, "unknown command '" + req.command + "': use start, stop or cancel");
}

bool RigCalibrationService::start(multicam_localization::CalibrateRig::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (collector_) return fail(res, "already collecting: call with 'stop' to solve or 'cancel'");
  collector_ =
      std::make_unique<calib::RigCollector>(calib::TargetSpec::parse(opt_.target), opt_.cameras, opt_.sync_window_s);
  started_ = ros::Time::now();
  std::fill(last_searched_.begin(), last_searched_.end(), ros::Time());
  image_subs_.clear();
  for (size_t i = 0; i < opt_.cameras.size(); ++i)
    image_subs_.push_back(nh_.subscribe<sensor_msgs::Image>(
        opt_.cameras[i] + "/image_raw", 10, [this, i](const sensor_msgs::ImageConstPtr& m) { on_image(i, m); }));
  res.success = true;
  res.message = "collecting board views (" + opt_.target + ") from " + std::to_string(opt_.cameras.size()) +
                " cameras: wave the board where cameras see it together, then call 'stop'";
  ROS_INFO("extrinsic_calibrator: rig: %s", res.message.c_str());
  return true;
}

// T_map_ref from the anchor camera's latest image (its pose from the reference points and tags);
// throws saying what is missing.
geometry::Transform RigCalibrationService::anchor_transform(const calib::RigSolution& sol,
                                                            const sensor_msgs::ImageConstPtr& anchor_image) const {
  int anchor_index = -1;
  for (size_t i = 0; i < opt_.cameras.size(); ++i)
    if (opt_.cameras[i] == opt_.anchor_camera) anchor_index = static_cast<int>(i);
  if (anchor_index < 0 || !sol.cameras[anchor_index].solved)
    throw std::invalid_argument("anchor camera '" + opt_.anchor_camera +
                                "' was not solved: set ~rig_anchor_camera to a solved one");
  if (!anchor_image) throw std::invalid_argument("no image from the anchor camera '" + opt_.anchor_camera + "'");
  try {
    auto inputs = opt_.inputs;
    inputs.reference = calib::read_reference_and_tags(opt_.reference_file, opt_.tags_file);
    const cv::Mat bgr = cv_bridge::toCvShare(anchor_image, "bgr8")->image;
    const auto a = calib::solve_camera_from_image("all", bgr, sol.cameras[anchor_index].calibration, inputs);
    return a.pose.T_camera_map.inverse() * sol.cameras[anchor_index].T_ref_camera.inverse();
  } catch (const std::exception& e) {
    throw std::runtime_error("anchoring to map with " + opt_.anchor_camera + "'s image: " + e.what() +
                             " (nothing published or saved)");
  }
}

void RigCalibrationService::add_solved_cameras(const calib::RigSolution& sol, const geometry::Transform& T_map_ref,
                                               const std::vector<sensor_msgs::CameraInfoConstPtr>& infos,
                                               std::vector<geometry::RigCamera>& rig,
                                               std::vector<calib::ExtrinsicReport>& report,
                                               multicam_localization::CalibrateRig::Response& res) const {
  for (size_t i = 0; i < sol.cameras.size(); ++i) {
    const auto& r = sol.cameras[i];
    if (!r.solved) continue;
    const std::string frame_id =
        (infos[i] && !infos[i]->header.frame_id.empty()) ? infos[i]->header.frame_id : r.name + "_optical";
    rig.push_back(calib::rig_camera_in_map(r, T_map_ref, frame_id));
    report.push_back(
        {r.name, r.rms_px, r.views, "rig:" + opt_.target + (opt_.anchor ? "+anchor" : ""), r.translation_sd_m.norm()});
    res.camera_names.push_back(r.name);
    res.camera_views.push_back(r.views);
    res.camera_rms_px.push_back(r.rms_px);
  }
}

std::string RigCalibrationService::solved_message(const calib::RigSolution& sol, size_t calibrated) const {
  std::ostringstream m;
  m << "calibrated " << calibrated << " of " << sol.cameras.size() << " cameras from " << sol.instants
    << " board instants, RMS " << sol.rms_px << " px"
    << (opt_.anchor ? ", anchored by " + opt_.anchor_camera
                    : ", not anchored (map = " + opt_.cameras[sol.reference] + "'s optical frame)")
    << "; saved " << opt_.extrinsics_file;
  for (const auto& e : sol.errors) m << "; ERROR " << e;
  return m.str();
}

bool RigCalibrationService::stop(multicam_localization::CalibrateRig::Response& res) {
  std::unique_ptr<calib::RigCollector> collector;
  std::vector<std::optional<camera::CameraCalibration>> intrinsics;
  std::vector<sensor_msgs::CameraInfoConstPtr> infos;
  sensor_msgs::ImageConstPtr anchor_image;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!collector_) return fail(res, "not collecting: call with 'start' first");
    collector = std::move(collector_);
    image_subs_.clear();
    infos = infos_;
    for (size_t i = 0; i < opt_.cameras.size(); ++i) {
      intrinsics.push_back(infos_[i]
                               ? std::optional<camera::CameraCalibration>(ros_glue::from_camera_info_msg(*infos_[i]))
                               : std::nullopt);
      if (opt_.cameras[i] == opt_.anchor_camera) anchor_image = latest_[i];
    }
  }
  calib::RigSolveOptions so;
  so.refine_intrinsics = opt_.calibrate_intrinsics;
  calib::RigSolution sol;
  try {
    sol = collector->solve(intrinsics, so);
  } catch (const std::exception& e) {
    return fail(res, std::string("rig calibration failed: ") + e.what() + " (nothing published or saved)");
  }
  geometry::Transform T_map_ref = geometry::Transform::Identity();
  if (opt_.anchor) {
    try {
      T_map_ref = anchor_transform(sol, anchor_image);
    } catch (const std::exception& e) {
      return fail(res, e.what());
    }
  }
  std::vector<geometry::RigCamera> rig;
  std::vector<calib::ExtrinsicReport> report;
  add_solved_cameras(sol, T_map_ref, infos, rig, report, res);
  try {
    calib::write_extrinsics_file(opt_.extrinsics_file, rig, report);
  } catch (const std::exception& e) {
    return fail(res, "cannot save " + opt_.extrinsics_file + ": " + e.what());
  }
  res.transforms = to_map_transforms(rig, ros::Time::now());
  broadcaster_.sendTransform(res.transforms);
  res.errors = sol.errors;
  res.rms_px = sol.rms_px;
  res.success = true;
  res.message = solved_message(sol, rig.size());
  ROS_INFO("extrinsic_calibrator: rig: %s", res.message.c_str());
  return true;
}

}  // namespace mcl::nodelets
