// Shared plumbing of the three detector nodelets: image in (raw, or JPEG from image_raw/compressed
// with an optional scaled decode), ObservationSet out as msg/Observations stamped with the image's
// stamp and frame, a debug image drawn only while someone subscribes, diagnostics; and
// (ReconfigurableDetectorNodelet) the detector rebuilt from each dynamic_reconfigure change.
#pragma once

#include "multicam_localization/Observations.h"
#include "multicam_localization/detect/draw.hpp"
#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/ros/conversions.hpp"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

namespace mcl::nodelets {

class DetectorNodelet : public nodelet::Nodelet {
 protected:
  // Reads the detector's parameters and builds it (throw std::exception to refuse the config).
  virtual void setup(ros::NodeHandle& nh, ros::NodeHandle& pnh) = 0;
  // Runs the detector. `image` is BGR (CV_8UC3) or mono8 as wanted_encoding() says, reduced by
  // `factor` (decode_scale()) from an image of full_size.
  virtual detect::ObservationSet run(const cv::Mat& image, int factor, cv::Size full_size) = 0;
  virtual std::string output_topic() const = 0;
  virtual std::string wanted_encoding() const { return sensor_msgs::image_encodings::BGR8; }
  // Scale denominator for the JPEG decode of image_raw/compressed (1, 2, 4, 8).
  virtual int decode_scale() const { return 1; }
  // Called after each Observations message went out (e.g. to broadcast tag poses), with the image
  // run() saw (reduced by factor; it may share the message's buffer: copy what is kept).
  virtual void published(const detect::ObservationSet&, const std_msgs::Header&, const cv::Mat& /*image*/,
                         int /*factor*/) {}
  // Detector-specific values for the node's diagnostics status.
  virtual void add_diagnostics(diagnostic_updater::DiagnosticStatusWrapper&) const {}

  std::string camera_name_;
  std::string frame_id_;

 private:
  void onInit() final {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    // camera_name: a parameter (camera_info carries none), by default the namespace's last part
    // (/cam1/blob_detector -> cam1), which is how mjpeg_camera nodes are laid out.
    std::string ns = nh.getNamespace();
    while (ns.size() > 1 && ns.back() == '/') ns.pop_back();
    pnh.param<std::string>("camera_name", camera_name_, ns.substr(ns.rfind('/') + 1));
    pnh.param<std::string>("frame_id", frame_id_, camera_name_ + "_optical");  // when the image has none
    pnh.param("compressed", compressed_, false);
    // Rolling shutter readout time (s, top row to bottom row; 0 = global shutter): each observation
    // then carries its row's exposure offset (msg/Observation exposure_offset_s).
    pnh.param("rolling_shutter_readout_s", readout_s_, 0.0);
    if (!(readout_s_ >= 0.0 && readout_s_ < 1.0)) {
      NODELET_FATAL("%s: ~rolling_shutter_readout_s must be in [0, 1) s, got %g", getName().c_str(), readout_s_);
      throw std::invalid_argument("~rolling_shutter_readout_s out of range");
    }
    try {
      setup(nh, pnh);
    } catch (const std::exception& e) {
      // Said here: nodelet's loader swallows the exception, and the process would exit unexplained.
      NODELET_FATAL("%s: %s", getName().c_str(), e.what());
      throw;
    }
    pub_ = nh.advertise<multicam_localization::Observations>(output_topic(), 5);
    it_ = std::make_unique<image_transport::ImageTransport>(pnh);
    debug_pub_ = it_->advertise("debug_image", 1);
    if (compressed_) {
      jpeg_sub_ = nh.subscribe("image_raw/compressed", 2, &DetectorNodelet::on_jpeg, this);
    } else {
      image_transport::ImageTransport it(nh);
      image_sub_ = it.subscribe("image_raw", 2, &DetectorNodelet::on_image, this);
    }
    updater_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, getName());
    updater_->setHardwareID(camera_name_);
    updater_->add(output_topic() + " detector", this, &DetectorNodelet::diagnose);
    diag_timer_ =
        nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->update(); });
    NODELET_INFO("%s: %s -> %s (camera %s)", getName().c_str(),
                 compressed_ ? nh.resolveName("image_raw/compressed").c_str() : nh.resolveName("image_raw").c_str(),
                 nh.resolveName(output_topic()).c_str(), camera_name_.c_str());
  }

  void on_image(const sensor_msgs::ImageConstPtr& msg) {
    cv_bridge::CvImageConstPtr cv;
    try {
      cv = cv_bridge::toCvShare(msg, wanted_encoding());
    } catch (const std::exception& e) {
      drop(std::string("cannot convert image (encoding '") + msg->encoding + "'): " + e.what());
      return;
    }
    process(cv->image, 1, cv->image.size(), msg->header);
  }

  void on_jpeg(const sensor_msgs::CompressedImageConstPtr& msg) {
    cv::Mat image;
    cv::Size full;
    const int scale = decode_scale();
    try {
      const auto header = jpeg_.read_header(msg->data.data(), msg->data.size());
      full = cv::Size(header.width, header.height);
      ingest::DecodeOptions options;
      options.scale_denominator = scale;
      options.format = wanted_encoding() == sensor_msgs::image_encodings::MONO8 ? ingest::PixelFormat::kMono8
                                                                                : ingest::PixelFormat::kBgr8;
      image = jpeg_.decode(msg->data.data(), msg->data.size(), options);
    } catch (const std::exception& e) {
      drop(std::string("cannot decode JPEG: ") + e.what());
      return;
    }
    // A scaled decode of a size not divisible by the scale rounds up: the last reduced pixel then
    // covers fewer full pixels, which only matters for blobs touching the right/bottom edge.
    process(image, scale, full, msg->header);
  }

  void process(const cv::Mat& image, int factor, cv::Size full, const std_msgs::Header& header) {
    const auto t0 = std::chrono::steady_clock::now();
    detect::ObservationSet set;
    try {
      set = run(image, factor, full);
    } catch (const std::exception& e) {
      drop(std::string("detector failed: ") + e.what());
      return;
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    set.camera_name = camera_name_;
    set.frame_id = header.frame_id.empty() ? frame_id_ : header.frame_id;
    set.stamp_s = header.stamp.toSec();
    if (readout_s_ > 0.0) detect::set_rolling_shutter_offsets(set, readout_s_);
    auto msg = boost::make_shared<multicam_localization::Observations>(ros_glue::to_observations_msg(set));
    msg->header.stamp = header.stamp;  // exact, not through a double
    pub_.publish(msg);
    published(set, header, image, factor);
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      ++frames_;
      last_detections_ = set.observations.size();
      total_ms_ += ms;
      max_ms_ = std::max(max_ms_, ms);
      stamps_.push_back(ros::WallTime::now());
      while (stamps_.size() > 50) stamps_.pop_front();
    }
    if (debug_pub_.getNumSubscribers() > 0) {
      cv::Mat canvas;
      if (image.channels() == 1)
        cv::cvtColor(image, canvas, cv::COLOR_GRAY2BGR);
      else
        canvas = image.clone();
      if (factor != 1) cv::resize(canvas, canvas, full, 0, 0, cv::INTER_NEAREST);
      detect::draw_observations(canvas, set);
      std_msgs::Header h = header;
      h.frame_id = set.frame_id;
      debug_pub_.publish(cv_bridge::CvImage(h, sensor_msgs::image_encodings::BGR8, canvas).toImageMsg());
    }
  }

  void drop(const std::string& why) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      ++drops_;
      last_error_ = why;
    }
    NODELET_WARN_THROTTLE(5.0, "%s: frame dropped: %s", getName().c_str(), why.c_str());
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    double rate = 0;
    if (stamps_.size() >= 2) rate = (stamps_.size() - 1) / std::max(1e-6, (stamps_.back() - stamps_.front()).toSec());
    if (frames_ == 0)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no image received yet");
    else if (!last_error_.empty() && drops_ > 0 && drops_ * 10 > frames_)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "dropping frames: " + last_error_);
    else
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "detecting");
    stat.add("camera_name", camera_name_);
    stat.add("input", compressed_ ? "image_raw/compressed" : "image_raw");
    stat.add("rate_hz", rate);
    stat.add("frames", frames_);
    stat.add("drops", drops_);
    stat.add("detections_last_frame", last_detections_);
    stat.add("processing_ms_mean", frames_ ? total_ms_ / frames_ : 0.0);
    stat.add("processing_ms_max", max_ms_);
    stat.add("last_error", last_error_);
    add_diagnostics(stat);
  }

  bool compressed_ = false;
  ros::Publisher pub_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Publisher debug_pub_;
  image_transport::Subscriber image_sub_;
  ros::Subscriber jpeg_sub_;
  ingest::JpegDecoder jpeg_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diag_timer_;
  std::mutex stats_mutex_;
  std::deque<ros::WallTime> stamps_;
  size_t frames_ = 0, drops_ = 0, last_detections_ = 0;
  double total_ms_ = 0, max_ms_ = 0;
  double readout_s_ = 0.0;
  std::string last_error_;
};

// A DetectorNodelet whose Detector (built from a Params) follows a dynamic_reconfigure Config
// served on the private namespace. detector_ is read and replaced under mutex_.
template <class Detector, class Params, class ConfigT>
class ReconfigurableDetectorNodelet : public DetectorNodelet {
 protected:
  using Config = ConfigT;

  // From setup(): builds the detector from `initial` (an exception refuses the nodelet's config), then
  // serves Config. Each change (the first one as the server starts) builds a detector from
  // params_for(config), which may adjust config (sent back to the clients), and swaps it in; when the
  // Detector refuses those parameters the previous detector stays.
  void serve_reconfigure(ros::NodeHandle& pnh, const Params& initial, std::function<Params(Config&)> params_for) {
    detector_ = std::make_unique<Detector>(initial);
    server_ = std::make_unique<dynamic_reconfigure::Server<Config>>(server_mutex_, pnh);
    server_->setCallback([this, params_for](Config& c, uint32_t) {
      const Params p = params_for(c);
      try {
        auto d = std::make_unique<Detector>(p);
        std::lock_guard<std::mutex> lock(mutex_);
        detector_ = std::move(d);
      } catch (const std::exception& e) {
        NODELET_ERROR("%s: reconfiguration refused, previous settings kept: %s", getName().c_str(), e.what());
      }
    });
  }

  detect::ObservationSet run(const cv::Mat& image, int, cv::Size) override {
    std::lock_guard<std::mutex> lock(mutex_);
    return detector_->detect(image);
  }

  mutable std::mutex mutex_;
  std::unique_ptr<Detector> detector_;

 private:
  boost::recursive_mutex server_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<Config>> server_;
};

}  // namespace mcl::nodelets
