// The mjpeg_camera node's body, shared by the node executable (src/nodes/mjpeg_camera.cpp) and the
// nodelet (src/nodelets/mjpeg_camera_nodelet.cpp): one MJPEG-over-HTTP camera in, image_raw/compressed
// (the camera's JPEG bytes, untouched), image_raw (bgr8, decoded only while subscribed) and
// camera_info out. See docs/nodes/mjpeg_camera.md.
#pragma once

#include "multicam_localization/ingest/frame_timing.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ingest/stream_client.hpp"
#include "multicam_localization/ros/camera_info_store.hpp"

#include "multicam_localization/MjpegCameraConfig.h"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>

#include <memory>
#include <mutex>
#include <string>

namespace mcl::ros_glue {

class MjpegCamera {
 public:
  // Reads the parameters from `pnh`, advertises on `nh`, starts streaming. Never throws because the
  // camera is unreachable; a missing/invalid ~url is logged as an error and reported by diagnostics.
  MjpegCamera(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~MjpegCamera();
  // A parameter was refused (logged as FATAL naming it and its range): the camera does not stream.
  bool parameters_refused() const { return parameters_refused_; }

 private:
  void on_frame(ingest::MjpegFrame&& frame, const ingest::FrameTiming& timing);
  void on_status(const std::string& message, bool is_error);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void read_credentials(ingest::StreamClientOptions& options);  // throws std::runtime_error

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
  bool parameters_refused_ = false;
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

}  // namespace mcl::ros_glue
