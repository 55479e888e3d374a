// mjpeg_camera: one MJPEG-over-HTTP camera in (mcl::ingest::MjpegStreamClient, libcurl, reconnecting),
// image_raw/compressed (the camera's JPEG bytes, untouched), image_raw (bgr8, decoded only while
// subscribed) and camera_info out; set_camera_info saves atomically. In a nodelet manager the decoded
// frames reach consumers as shared pointers, without serialization. See docs/nodes/mjpeg_camera.md.

#include "body_nodelet.hpp"
#include "camera_info_store.hpp"
#include "multicam_localization/ingest/credentials.hpp"
#include "multicam_localization/ingest/frame_timing.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/stream_client.hpp"

#include "multicam_localization/MjpegCameraConfig.h"
#include "multicam_localization/ros/param_checks.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <pluginlib/class_list_macros.hpp>

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>

namespace mcl::nodelets {

class MjpegCamera {
 public:
  // Reads the parameters from `pnh`, advertises on `nh`, starts streaming. Throws std::invalid_argument
  // naming a refused parameter and its range. Never throws because the camera is unreachable; a
  // missing/invalid ~url is logged as an error and reported by diagnostics.
  MjpegCamera(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~MjpegCamera();

 private:
  void on_frame(ingest::MjpegFrame&& frame, const ingest::FrameTiming& timing);
  void on_status(const std::string& message, bool is_error);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void read_credentials(ingest::StreamClientOptions& options);  // throws std::runtime_error
  /// The ~ parameters into options and members; throws std::invalid_argument naming a refused one.
  void read_params(ingest::StreamClientOptions& options, std::string& camera_info_url, double& rate_limit_hz);
  /// The dynamic_reconfigure server for rate_limit_hz, latency_s and fast_decode.
  void start_reconfigure_server();
  /// The image, compressed and camera_info topics, and the camera_info store behind set_camera_info.
  void advertise(const std::string& camera_info_url);
  /// The stream client, started; on a refused ~url only logged and left for diagnostics to report.
  void start_streaming(const ingest::StreamClientOptions& options);

  ros::NodeHandle nh_, pnh_;
  std::string camera_name_, frame_id_;
  double latency_s_ = 0;
  double stall_timeout_s_ = 2;
  ros::Publisher compressed_pub_, image_pub_, info_pub_;
  std::unique_ptr<CameraInfoStore> info_store_;
  diagnostic_updater::Updater updater_;
  ros::Timer diagnostics_timer_;
  std::unique_ptr<dynamic_reconfigure::Server<multicam_localization::MjpegCameraConfig>> reconfigure_;
  multicam_localization::MjpegCameraConfig applied_config_;
  std::unique_ptr<ingest::MjpegStreamClient> client_;
  std::string config_error_;
  std::string info_problem_;  // set when camera_info_url did not load (until set_camera_info succeeds)

  // Touched on the client thread (frames) and the spinner (diagnostics).
  std::mutex mutex_;
  ingest::JpegDecoder decoder_;
  ingest::RateLimiter limiter_;
  ingest::DecodeOptions decode_options_;
  ingest::RateMeter fps_meter_, bytes_meter_;
  uint64_t published_ = 0, rate_limited_ = 0, decode_failures_ = 0, server_stamps_ = 0;
  std::string last_decode_error_;
  ingest::DropRate drop_rate_{10.0};
  double warn_drop_fraction_ = 0.01;
  bool size_mismatch_warned_ = false;
};

namespace {
double steady_now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

MjpegCamera::MjpegCamera(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), updater_(nh, pnh, pnh.getNamespace()) {
  ingest::StreamClientOptions options;
  std::string camera_info_url;
  double rate_limit_hz = 0;
  read_params(options, camera_info_url, rate_limit_hz);
  stall_timeout_s_ = options.stall_timeout_s;
  limiter_.set_rate(rate_limit_hz);
  start_reconfigure_server();
  advertise(camera_info_url);
  updater_.setHardwareID(camera_name_);
  updater_.add(camera_name_ + " stream", this, &MjpegCamera::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  start_streaming(options);
}

void MjpegCamera::read_params(ingest::StreamClientOptions& options, std::string& camera_info_url,
                              double& rate_limit_hz) {
  pnh_.param<std::string>("url", options.url, "");
  pnh_.param<std::string>("camera_name", camera_name_, "camera");
  pnh_.param<std::string>("frame_id", frame_id_, camera_name_ + "_optical");
  pnh_.param<std::string>("camera_info_url", camera_info_url, "");
  try {
    // Every numeric parameter is checked: a bad one is refused by name with its range, and the
    // node does not stream rather than run with a value nobody asked for.
    options.parser.max_frame_bytes = static_cast<size_t>(
        ros_glue::checked_int_param(pnh_, "max_frame_bytes", 8 << 20, 1024, 1 << 30, "upper bound on bytes per part"));
    options.connect_timeout_s = ros_glue::checked_double_param(pnh_, "connect_timeout_s", 3.0, 0.01, 600);
    options.stall_timeout_s = ros_glue::checked_double_param(pnh_, "stall_timeout_s", 2.0, 0.01, 600,
                                                             "no byte or no complete frame for this long: reconnect");
    options.reconnect_max_s = ros_glue::checked_double_param(pnh_, "reconnect_max_s", 1.0, 0.1, 600);
    options.snapshot_rate_hz = ros_glue::checked_double_param(pnh_, "snapshot_rate_hz", 10.0, 0.01, 1000);
    latency_s_ = ros_glue::checked_double_param(pnh_, "latency_s", 0.0, 0.0, 2.0);
    rate_limit_hz = ros_glue::checked_double_param(pnh_, "rate_limit_hz", 0.0, 0.0, 120.0, "0: every frame");
    warn_drop_fraction_ = ros_glue::checked_double_param(
        pnh_, "warn_drop_fraction", 0.01, 0.0, 1.0, "share of dropped parts over 10 s that turns diagnostics to WARN");
    // The reconfigurable ones once more against cfg/MjpegCamera.cfg (type and range).
    ros_glue::check_params_against_cfg<multicam_localization::MjpegCameraConfig>(pnh_);
    read_credentials(options);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("bad parameters: ") + e.what());
  }
}

void MjpegCamera::start_reconfigure_server() {
  // rate_limit_hz, latency_s, fast_decode may change while streaming (cfg/MjpegCamera.cfg, whose
  // ranges dynamic_reconfigure enforces); the server starts from the ~ parameters checked above.
  reconfigure_ = std::make_unique<dynamic_reconfigure::Server<multicam_localization::MjpegCameraConfig>>(pnh_);
  reconfigure_->setCallback([this](multicam_localization::MjpegCameraConfig& config, uint32_t) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (const std::string bad = ros_glue::non_finite_field(config); !bad.empty()) {
      // Refused: the server answers with (and keeps) the settings in force.
      ROS_ERROR("%s: reconfigure refused: %s is not a finite number; settings unchanged", camera_name_.c_str(),
                bad.c_str());
      config = applied_config_;
      return;
    }
    applied_config_ = config;
    limiter_.set_rate(config.rate_limit_hz);
    latency_s_ = config.latency_s;
    decode_options_.fast_dct = decode_options_.fast_upsample = config.fast_decode;
  });
}

void MjpegCamera::advertise(const std::string& camera_info_url) {
  // CompressedImage published directly under the name image_transport's "compressed" plugin uses
  // (the plugins are not packaged on Debian): subscribers with image_transport compressed, rqt and
  // rosbag see the usual topic, and the camera's bytes are never decoded or re-encoded.
  compressed_pub_ = nh_.advertise<sensor_msgs::CompressedImage>("image_raw/compressed", 2);
  image_pub_ = nh_.advertise<sensor_msgs::Image>("image_raw", 2);
  info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("camera_info", 2);
  // set_camera_info saves atomically after checking the calibration (camera_info_manager writes
  // in place and saves anything).
  info_store_ = std::make_unique<CameraInfoStore>(nh_, camera_name_, camera_info_url);
  if (!info_store_->load_error().empty()) {
    info_problem_ = "camera_info_url '" + camera_info_url +
                    "' does not load: uncalibrated camera_info (calibrate the"
                    " intrinsics, whose first save writes that file, or fix the URL)";
  }
}

void MjpegCamera::start_streaming(const ingest::StreamClientOptions& options) {
  try {
    client_ = std::make_unique<ingest::MjpegStreamClient>(
        options, [this](ingest::MjpegFrame&& f, const ingest::FrameTiming& t) { on_frame(std::move(f), t); },
        [this](const std::string& m, bool e) { on_status(m, e); });
  } catch (const std::invalid_argument& e) {
    config_error_ = std::string("bad parameters: ") + e.what() + " (set ~url to the camera's MJPEG URL)";
    ROS_ERROR("%s: %s", camera_name_.c_str(), config_error_.c_str());
    return;
  }
  ROS_INFO("%s: streaming %s as frame '%s'", camera_name_.c_str(),
           ingest::MjpegStreamClient::redact_url(options.url).c_str(), frame_id_.c_str());
  client_->start();
}

void MjpegCamera::read_credentials(ingest::StreamClientOptions& options) {
  std::string credentials_file, username, password;
  pnh_.param<std::string>("credentials_file", credentials_file, "");
  pnh_.param<std::string>("username", username, "");
  pnh_.param<std::string>("password", password, "");
  if (!credentials_file.empty()) {
    const ingest::Credentials c =
        ingest::read_credentials_file(credentials_file);  // throws, never quoting the password
    options.username = c.username;
    options.password = c.password;
    if (!password.empty()) ROS_WARN("%s: ~password ignored: ~credentials_file is set", camera_name_.c_str());
    return;
  }
  options.username = username;
  options.password = password;
  const std::string redacted = ingest::MjpegStreamClient::redact_url(options.url);
  if (!password.empty() || redacted != options.url) {
    ROS_WARN(
        "%s: the camera password is in a ROS parameter (~password or ~url), readable with rosparam get "
        "and roslaunch --dump-params; put user:password in a file only you can read (chmod 600) and set "
        "~credentials_file instead",
        camera_name_.c_str());
  }
}

MjpegCamera::~MjpegCamera() {
  if (client_) client_->stop();
}

void MjpegCamera::on_status(const std::string& message, bool is_error) {
  if (is_error) {
    ROS_WARN_THROTTLE(5.0, "%s: %s; retrying", camera_name_.c_str(), message.c_str());
  } else {
    ROS_INFO("%s: %s", camera_name_.c_str(), message.c_str());
  }
}

void MjpegCamera::on_frame(ingest::MjpegFrame&& frame, const ingest::FrameTiming& timing) {
  const ros::Time receipt = ros::Time::now();
  std::lock_guard<std::mutex> lock(mutex_);
  fps_meter_.add(timing.receipt_steady_s);
  bytes_meter_.add(timing.receipt_steady_s, static_cast<double>(frame.data.size()));
  if (!limiter_.accept(timing.receipt_steady_s)) {
    ++rate_limited_;
    return;
  }
  const ingest::FrameStamp stamp = ingest::choose_stamp(frame.timestamp_s, receipt.toSec(), latency_s_);
  server_stamps_ += stamp.from_server ? 1 : 0;
  std_msgs::Header header;
  header.stamp.fromSec(std::max(0.0, stamp.stamp_s));  // sim time before the first /clock is 0
  header.frame_id = frame_id_;

  sensor_msgs::CameraInfoPtr info(new sensor_msgs::CameraInfo(info_store_->get()));
  sensor_msgs::ImagePtr image;
  // A frame that is not a readable JPEG goes out on neither topic: consumers of
  // image_raw/compressed would get the same corrupt bytes that image_raw refused.
  try {
    const ingest::JpegHeader jpeg = decoder_.read_header(frame.data.data(), frame.data.size());
    if (image_pub_.getNumSubscribers() > 0) {
      image.reset(new sensor_msgs::Image);
      image->header = header;
      image->width = static_cast<uint32_t>(jpeg.width);
      image->height = static_cast<uint32_t>(jpeg.height);
      image->encoding = sensor_msgs::image_encodings::BGR8;
      image->step = image->width * 3;
      image->data.resize(static_cast<size_t>(image->step) * image->height);
      cv::Mat target(jpeg.height, jpeg.width, CV_8UC3, image->data.data(), image->step);
      decoder_.decode_into(frame.data.data(), frame.data.size(), target, decode_options_);  // into the message
    }
  } catch (const std::exception& e) {
    ++decode_failures_;
    last_decode_error_ = e.what();
    ROS_WARN_THROTTLE(5.0, "%s: dropped an undecodable frame from both topics: %s", camera_name_.c_str(), e.what());
    return;
  }
  if (info->width == 0 && image) {  // uncalibrated: still tell consumers the image size
    info->width = image->width;
    info->height = image->height;
  } else if (image && (info->width != image->width || info->height != image->height) && !size_mismatch_warned_) {
    size_mismatch_warned_ = true;
    ROS_WARN("%s: camera_info is for %ux%u but the camera sends %ux%u; recalibrate or fix camera_info_url",
             camera_name_.c_str(), info->width, info->height, image->width, image->height);
  }
  info->header = header;

  sensor_msgs::CompressedImagePtr compressed(new sensor_msgs::CompressedImage);
  compressed->header = header;
  compressed->format = "jpeg";
  compressed->data = std::move(frame.data);
  compressed_pub_.publish(compressed);
  if (image) image_pub_.publish(image);
  info_pub_.publish(info);
  ++published_;
}

void MjpegCamera::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  if (!client_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, config_error_);
    return;
  }
  const ingest::StreamClientStats s = client_->stats();
  const double now = steady_now_s();
  std::lock_guard<std::mutex> lock(mutex_);
  const double since_last = s.last_frame_steady_s > 0 ? now - s.last_frame_steady_s : -1;
  drop_rate_.update(now, s.frames + s.parser.dropped_parts(), s.parser.dropped_parts() + decode_failures_);
  const double drop_fraction = drop_rate_.fraction();
  if (s.last_frame_steady_s == 0) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR,
                   "no frame yet" + (s.last_error.empty() ? std::string() : ": " + s.last_error));
  } else if (since_last > stall_timeout_s_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR,
                   "no frame for " + std::to_string(since_last) + " s: " + s.last_error);
  } else if (!info_problem_.empty() && !info_store_->calibrated()) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "streaming, but " + info_problem_);
  } else if (drop_fraction > warn_drop_fraction_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                   "streaming, but " + std::to_string(static_cast<int>(100 * drop_fraction + 0.5)) +
                       " % of the parts of the last 10 s were dropped (see the counters)");
  } else {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "streaming");
  }
  status.add("fps (received)", fps_meter_.rate(now));
  status.add("bytes/s", bytes_meter_.size_rate(now));
  status.add("frames received", s.frames);
  status.add("frames published", published_);
  status.add("dropped by rate_limit_hz", rate_limited_);
  status.add("malformed parts", s.parser.malformed_parts);
  status.add("oversize parts", s.parser.oversize_parts);
  status.add("content-length mismatches", s.parser.content_length_mismatches);
  status.add("parts without EOI", s.parser.missing_eoi_parts);
  status.add("undecodable frames", decode_failures_);
  status.add("dropped parts", s.parser.dropped_parts() + decode_failures_);
  status.add("stamps from server header", server_stamps_);
  status.add("camera_info calibrated", info_store_->calibrated());
  status.add("reconnects", s.reconnects);
  status.add("stalls", s.stalls);
  status.add("no-frame timeouts", s.no_frame_timeouts);
  status.add("connected", s.connected);
  status.add("last HTTP status", s.last_http_status);
  status.add("time since last frame (s)", since_last);
  status.add("last error", s.last_error.empty() ? last_decode_error_ : s.last_error);
}

class MjpegCameraNodelet : public BodyNodelet<MjpegCamera> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::MjpegCameraNodelet, nodelet::Nodelet)
