#include "localizer_cameras.hpp"

#include "multicam_localization/io/atomic_file.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/ros/time_offset_params.hpp"

#include <cmath>

namespace mcl::nodelets {

LocalizerCameraOptions read_localizer_camera_options(const ros::NodeHandle& pnh) {
  LocalizerCameraOptions o;
  XmlRpc::XmlRpcValue list;
  if (pnh.getParam("cameras", list)) {
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray)
      throw std::invalid_argument("~cameras must be a list of camera names, e.g. [cam1, cam2]");
    for (int i = 0; i < list.size(); ++i) {
      if (list[i].getType() != XmlRpc::XmlRpcValue::TypeString)
        throw std::invalid_argument("~cameras must be a list of camera names (strings)");
      o.cameras.push_back(static_cast<std::string>(list[i]));
    }
  }
  pnh.param<std::string>("observations_topic", o.observations_topic, o.observations_topic);
  pnh.param<std::string>("class_name", o.class_name, o.class_name);
  pnh.param<std::string>("map_frame", o.map_frame, o.map_frame);
  pnh.param("marker_radius_m", o.marker_radius_m, o.marker_radius_m);
  pnh.param("default_pixel_sigma_px", o.default_pixel_sigma_px, o.default_pixel_sigma_px);
  pnh.param("time_offset_std_s", o.time_offset_std_s, o.time_offset_std_s);
  pnh.param("save_time_offsets", o.save_time_offsets, o.save_time_offsets);
  pnh.param("publish_accepted", o.publish_accepted, o.publish_accepted);
  o.time_offsets_s =
      ros_glue::read_time_offset_params(pnh, &o.time_offsets_file, &o.saved_time_offsets, &o.saved_age_s);
  if (!(o.marker_radius_m >= 0.0 && o.marker_radius_m < 1.0))
    throw std::invalid_argument("~marker_radius_m must be in [0, 1) m, got " + std::to_string(o.marker_radius_m));
  if (!(o.default_pixel_sigma_px > 0.0 && o.default_pixel_sigma_px < 100.0))
    throw std::invalid_argument("~default_pixel_sigma_px must be in (0, 100) px");
  if (!(o.time_offset_std_s > 0.0 && o.time_offset_std_s <= 1.0))
    throw std::invalid_argument("~time_offset_std_s must be in (0, 1] s, got " + std::to_string(o.time_offset_std_s));
  return o;
}

LocalizerCameras::LocalizerCameras(ros::NodeHandle& nh, const LocalizerCameraOptions& options,
                                   motion::FusionFilter& filter, std::function<void()> on_accepted)
    : options_(options), filter_(filter), on_accepted_(std::move(on_accepted)), tf_listener_(tf_buffer_) {
  for (const auto& name : options_.cameras) {
    auto camera = std::make_unique<Camera>();
    camera->name = name;
    Camera* c = camera.get();
    camera->info_sub = nh.subscribe<sensor_msgs::CameraInfo>(name + "/camera_info", 1,
                                                             [c](const sensor_msgs::CameraInfoConstPtr& msg) {
                                                               c->info = *msg;
                                                               c->has_info = msg->K[0] > 0.0 && msg->width > 0;
                                                             });
    camera->observations_sub = nh.subscribe<multicam_localization::Observations>(
        name + "/" + options_.observations_topic, 20,
        [this, c](const multicam_localization::ObservationsConstPtr& msg) { on_observations(*c, *msg); });
    if (options_.publish_accepted)
      camera->accepted_pub = nh.advertise<multicam_localization::Observations>(name + "/marker_accepted", 10);
    cameras_.push_back(std::move(camera));
  }
  if (!options_.time_offsets_file.empty() && options_.save_time_offsets && enabled())
    save_timer_ = nh.createWallTimer(ros::WallDuration(10.0), [this](const ros::WallTimerEvent&) {
      const std::string error = save_time_offsets();
      if (!error.empty()) ROS_WARN_THROTTLE(60.0, "localizer: %s", error.c_str());
    });
}

LocalizerCameras::~LocalizerCameras() {
  const std::string error = save_time_offsets();
  if (!error.empty()) ROS_WARN("localizer: %s", error.c_str());
}

bool LocalizerCameras::refresh_model(Camera& camera, const std::string& frame_id) {
  // The calibration may be redone while we run: look the tf up again now and then.
  const ros::WallTime now = ros::WallTime::now();
  if (camera.has_tf && camera.frame_id == frame_id && (now - camera.last_tf_lookup).toSec() < 5.0) return true;
  geometry_msgs::TransformStamped tf;
  try {
    tf = tf_buffer_.lookupTransform(options_.map_frame, frame_id, ros::Time(0));
  } catch (const std::exception&) {
    return camera.has_tf && camera.frame_id == frame_id;  // keep the one we had
  }
  camera.last_tf_lookup = now;
  motion::CameraModel model;
  model.name = camera.name;
  try {
    model.camera = ros_glue::from_camera_info_msg(camera.info).pinhole();
  } catch (const std::exception& e) {
    ROS_WARN_THROTTLE(10.0, "localizer: camera_info of %s unusable: %s", camera.name.c_str(), e.what());
    return false;
  }
  model.T_map_camera = ros_glue::from_transform_msg(tf.transform);
  model.marker_radius_m = options_.marker_radius_m;
  motion::TimeOffsetParams timing;
  const auto start = options_.time_offsets_s.find(camera.name);
  timing.initial_offset_s = start == options_.time_offsets_s.end() ? 0.0 : start->second;
  timing.initial_std_s = options_.time_offset_std_s;
  // read_time_offset_params keeps a saved entry only where no ~time_offsets_s names the camera.
  const auto saved = options_.saved_time_offsets.find(camera.name);
  if (saved != options_.saved_time_offsets.end())
    timing = motion::warm_started(timing, saved->second, options_.saved_age_s);
  camera.index = filter_.add_camera(model, timing);
  camera.has_tf = true;
  camera.frame_id = frame_id;
  return true;
}

void LocalizerCameras::on_observations(Camera& camera, const multicam_localization::Observations& msg) {
  if (!camera.has_info) {
    ++camera.without_info;
    return;
  }
  if (!refresh_model(camera, msg.header.frame_id)) {
    ++camera.without_tf;
    return;
  }
  // The candidate of the class nearest the prediction (before initialization: the largest), by the
  // rule the offline evaluation uses too.
  std::vector<motion::MarkerCandidate> candidates;
  std::vector<const multicam_localization::Observation*> sources;
  for (const auto& o : msg.observations) {
    if (!options_.class_name.empty() && o.class_name != options_.class_name) continue;
    sources.push_back(&o);
    motion::MarkerCandidate c;
    c.pixel_px = Eigen::Vector2d(o.x_px, o.y_px);
    c.cov_px2 << o.covariance_px2[0], o.covariance_px2[1], o.covariance_px2[2], o.covariance_px2[3];
    if (c.cov_px2.isZero())
      c.cov_px2 = options_.default_pixel_sigma_px * options_.default_pixel_sigma_px * Eigen::Matrix2d::Identity();
    c.area_px2 = o.area_px2;
    // A rolling shutter exposes the marker's row exposure_offset_s after the frame's stamp (the
    // detector's ~rolling_shutter_readout_s; 0 for a global shutter).
    c.exposure_offset_s = std::isfinite(o.exposure_offset_s) ? o.exposure_offset_s : 0.0;
    candidates.push_back(c);
  }
  const int picked = motion::pick_marker_candidate(filter_.predicted_pixel(camera.index), candidates);
  if (picked < 0) {
    ++camera.without_marker;
    answer(camera, msg, nullptr);
    return;
  }
  const motion::MarkerCandidate& best = candidates[static_cast<size_t>(picked)];
  const double frame_stamp = msg.header.stamp.isZero() ? ros::Time::now().toSec() : msg.header.stamp.toSec();
  const double stamp = frame_stamp + best.exposure_offset_s;
  const auto result = filter_.add_camera_observation(camera.index, stamp, best.pixel_px, best.cov_px2);
  if (result == motion::FusionFilter::FixResult::kAccepted || result == motion::FusionFilter::FixResult::kInitialized) {
    accepted_times_.push_back(ros::WallTime::now().toSec());
    answer(camera, msg, sources[static_cast<size_t>(picked)]);
    if (on_accepted_) on_accepted_();
  } else if (result == motion::FusionFilter::FixResult::kRejectedOutlier) {
    answer(camera, msg, nullptr);
  }  // too old or invalid: the frame says nothing about the marker's colour
}

void LocalizerCameras::answer(Camera& camera, const multicam_localization::Observations& frame,
                              const multicam_localization::Observation* accepted) {
  if (!camera.accepted_pub || camera.accepted_pub.getNumSubscribers() == 0) return;
  auto out = boost::make_shared<multicam_localization::Observations>();
  out->header = frame.header;  // the frame's exact stamp: the detector matches its answer by it
  out->camera_name = frame.camera_name;
  out->image_width = frame.image_width;
  out->image_height = frame.image_height;
  out->detector = frame.detector;
  if (accepted) out->observations.push_back(*accepted);
  camera.accepted_pub.publish(out);
}

double LocalizerCameras::accepted_rate_hz(double now) {
  while (!accepted_times_.empty() && accepted_times_.front() < now - 5.0) accepted_times_.pop_front();
  return accepted_times_.size() / 5.0;
}

void LocalizerCameras::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) const {
  for (const auto& c : cameras_) {
    const std::string& n = c->name;
    if (c->index < 0) {
      stat.add(n + " state", !c->has_info
                                 ? "no camera_info yet"
                                 : "no tf " + options_.map_frame + " -> its optical frame (calibrate the extrinsics)");
      continue;
    }
    const auto& st = filter_.camera_stats(c->index);
    stat.add(n + " time_offset_ms", filter_.time_offset_s(c->index) * 1e3);
    stat.add(n + " time_offset_std_ms", filter_.time_offset_std_s(c->index) * 1e3);
    stat.add(n + " stamp_jitter_ms", filter_.stamp_jitter_s(c->index) * 1e3);
    stat.add(n + " pixel_noise_scale", filter_.pixel_noise_scale(c->index));
    stat.add(n + " observations_accepted", st.accepted);
    stat.add(n + " observations_rejected_outlier", st.rejected_outlier);
    stat.add(n + " observations_rejected_too_old", st.rejected_too_old);
    stat.add(n + " observations_rejected_invalid", st.rejected_invalid);
    stat.add(n + " frames_without_marker", c->without_marker);
  }
}

std::string LocalizerCameras::save_time_offsets() const {
  if (options_.time_offsets_file.empty() || !options_.save_time_offsets || !enabled()) return "";
  std::map<std::string, motion::SavedTimeOffset> offsets;
  for (const auto& c : cameras_) {
    if (c->index < 0 || filter_.camera_stats(c->index).accepted == 0) continue;
    offsets[c->name] = {filter_.time_offset_s(c->index), filter_.time_offset_std_s(c->index),
                        filter_.stamp_jitter_s(c->index)};
  }
  if (offsets.empty()) return "";
  try {
    io::write_file_atomically(options_.time_offsets_file, motion::time_offsets_to_yaml(offsets));
  } catch (const std::exception& e) {
    return std::string("cannot save the time offsets: ") + e.what();
  }
  return "";
}

}  // namespace mcl::nodelets
