// intrinsic_calibrator: collects chessboard views from a camera's image_raw (on a worker thread, so
// the image callback never blocks), publishes progress on ~progress and in the log, and on
// ~calibrate computes, checks and stores the calibration through the camera's set_camera_info.
// Thresholds and calibration options: dynamic_reconfigure (cfg/IntrinsicCalibrator.cfg), whose
// initial values are the node's private parameters of the same names.
#include "multicam_localization/calib/view_collector.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/CalibrateIntrinsics.h"
#include "multicam_localization/IntrinsicCalibratorConfig.h"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/SetCameraInfo.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace {

class IntrinsicCalibratorNode {
 public:
  IntrinsicCalibratorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : updater_(nh, pnh) {
    const auto board = mcl::calib::BoardSpec::parse(pnh.param<std::string>("board", "9x6"),
                                                    pnh.param("square_size_m", 0.025));
    camera_name_ = pnh.param<std::string>("camera_name", "camera");
    collector_ = std::make_unique<mcl::calib::ViewCollector>(board, mcl::calib::IntrinsicOptions{});
    // Calls reconfigure() at once with the private parameters (or the .cfg defaults).
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<Config>>(reconfigure_mutex_, pnh);
    reconfigure_->setCallback([this](Config& c, uint32_t) { reconfigure(c); });

    progress_pub_ = pnh.advertise<diagnostic_msgs::DiagnosticStatus>("progress", 1, true);
    set_info_ = nh.serviceClient<sensor_msgs::SetCameraInfo>("set_camera_info");
    image_sub_ = nh.subscribe("image_raw", 2, &IntrinsicCalibratorNode::on_image, this);
    service_ = pnh.advertiseService("calibrate", &IntrinsicCalibratorNode::on_calibrate, this);
    updater_.setHardwareID(camera_name_);
    updater_.add("intrinsic calibration", this, &IntrinsicCalibratorNode::diagnose);
    timer_ = nh.createWallTimer(ros::WallDuration(pnh.param("progress_period_s", 2.0)),
                                [this](const ros::WallTimerEvent&) { report(); });
    worker_ = std::thread([this] { work(); });
  }
  ~IntrinsicCalibratorNode() {
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      stop_ = true;
    }
    queue_cv_.notify_all();
    worker_.join();
  }

 private:
  using Config = multicam_localization::IntrinsicCalibratorConfig;

  void reconfigure(const Config& c) {
    mcl::calib::IntrinsicOptions opt;
    opt.fix_aspect_ratio = c.fix_aspect_ratio;
    opt.zero_tangential = c.zero_tangent_dist;
    opt.fix_principal_point = c.fix_principal_point;
    opt.rational_model = c.rational_model;
    opt.fix_k3 = c.fix_k3;
    opt.fisheye = c.fisheye;
    opt.focal_length_mm = c.focal_length_mm;
    opt.sensor_width_mm = c.sensor_width_mm;
    opt.focal_tolerance_fraction = c.focal_tolerance_fraction;
    opt.min_views = c.min_views;
    opt.outlier_factor = c.outlier_factor;
    opt.outlier_min_rms_px = c.outlier_min_rms_px;
    mcl::calib::CollectorOptions col;
    col.min_view_distance = c.min_view_distance;
    col.min_sharpness = c.min_sharpness;
    col.max_views = c.max_views;
    col.estimate_after_views = c.estimate_after_views;
    std::lock_guard<std::mutex> lock(collector_mutex_);
    collector_->set_options(opt, col);
    max_rms_px_ = c.max_rms_px;
  }

  // Keeps only the newest frame: a frame arriving while the worker is busy replaces the pending one.
  void on_image(const sensor_msgs::ImageConstPtr& msg) {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (pending_) ++dropped_;
    pending_ = msg;
    queue_cv_.notify_one();
  }

  void work() {
    for (;;) {
      sensor_msgs::ImageConstPtr msg;
      {
        std::unique_lock<std::mutex> lock(queue_mutex_);
        queue_cv_.wait(lock, [this] { return stop_ || pending_; });
        if (stop_) return;
        msg = pending_;
        pending_.reset();
      }
      try {
        const cv::Mat grey = cv_bridge::toCvShare(msg, "mono8")->image;
        std::lock_guard<std::mutex> lock(collector_mutex_);
        if (collector_->add_frame(grey) == mcl::calib::FrameVerdict::Added) {
          ROS_INFO("intrinsic_calibrator: view %d added", collector_->progress().added);
        }
      } catch (const std::exception& e) {
        ++bad_frames_;
        std::lock_guard<std::mutex> lock(queue_mutex_);
        last_error_ = e.what();
      }
    }
  }

  void report() {
    std::lock_guard<std::mutex> lock(collector_mutex_);
    const auto& p = collector_->progress();
    diagnostic_msgs::DiagnosticStatus st;
    st.name = "intrinsic_calibrator";
    st.hardware_id = camera_name_;
    st.level = p.coverage.good_enough() ? diagnostic_msgs::DiagnosticStatus::OK : diagnostic_msgs::DiagnosticStatus::WARN;
    st.message = p.coverage.good_enough() ? "coverage sufficient: call ~calibrate" : "collecting views";
    const auto kv = [&](const std::string& k, double v) {
      diagnostic_msgs::KeyValue e;
      e.key = k;
      e.value = std::to_string(v);
      st.values.push_back(e);
    };
    kv("views", p.added);
    kv("frames", p.frames);
    kv("no_board", p.no_board);
    kv("blurred", p.blurred);
    kv("duplicates", p.duplicates);
    kv("coverage_x", p.coverage.x);
    kv("coverage_y", p.coverage.y);
    kv("coverage_size", p.coverage.size);
    kv("coverage_skew", p.coverage.skew);
    kv("rms_estimate_px", p.rms_estimate_px);
    progress_pub_.publish(st);
    ROS_INFO("intrinsic_calibrator: %d views (%d frames, %d without board, %d blurred, %d duplicates), coverage x %.2f"
             " y %.2f size %.2f skew %.2f, rms estimate %.3f px",
             p.added, p.frames, p.no_board, p.blurred, p.duplicates, p.coverage.x, p.coverage.y, p.coverage.size,
             p.coverage.skew, p.rms_estimate_px);
    updater_.update();
  }

  bool on_calibrate(multicam_localization::CalibrateIntrinsics::Request& req,
                    multicam_localization::CalibrateIntrinsics::Response& res) {
    mcl::calib::IntrinsicResult result;
    double max_rms_px = 0;
    try {
      std::lock_guard<std::mutex> lock(collector_mutex_);
      max_rms_px = max_rms_px_;
      result = collector_->calibrate(camera_name_);
    } catch (const std::exception& e) {
      res.success = false;
      res.message = std::string("calibration failed: ") + e.what();
      return true;
    }
    res.rms_px = result.rms_px;
    res.views_used = result.used_views.size();
    res.views_rejected = result.rejected_views.size();
    res.per_view_rms_px = result.per_view_rms_px;
    res.coverage_x = result.coverage.x;
    res.coverage_y = result.coverage.y;
    res.coverage_size = result.coverage.size;
    res.coverage_skew = result.coverage.skew;
    res.camera_info = mcl::ros_glue::to_camera_info_msg(result.calibration);
    std::string notes;
    for (const auto& w : result.warnings) notes += "; " + w;
    if (!(result.rms_px <= max_rms_px)) {
      res.success = false;
      res.message = "RMS " + std::to_string(result.rms_px) + " px exceeds ~max_rms_px " + std::to_string(max_rms_px) +
                    ": nothing saved; hold the board still, check ~board and ~square_size_m, collect sharper views" + notes;
      return true;
    }
    if (result.focal_check.checked && !result.focal_check.ok) {
      res.success = false;
      res.message = "focal length check failed, nothing saved: " + result.focal_check.message;
      return true;
    }
    if (req.save) {
      sensor_msgs::SetCameraInfo srv;
      srv.request.camera_info = res.camera_info;
      if (!set_info_.call(srv) || !srv.response.success) {
        res.success = false;
        res.message = "calibration computed (RMS " + std::to_string(result.rms_px) + " px) but set_camera_info on " +
                      set_info_.getService() + " failed: " +
                      (srv.response.status_message.empty() ? "service unavailable: is the camera node running?"
                                                           : srv.response.status_message);
        return true;
      }
    }
    res.success = true;
    res.message = "calibrated from " + std::to_string(res.views_used) + " views, RMS " + std::to_string(result.rms_px) +
                  " px" + (req.save ? ", saved through " + set_info_.getService() : ", not saved") + notes;
    ROS_INFO("intrinsic_calibrator: %s", res.message.c_str());
    return true;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& st) {
    st.summary(bad_frames_ ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK,
               bad_frames_ ? "bad frames seen" : "ok");
    st.add("dropped_frames (worker busy)", dropped_.load());
    st.add("bad_frames", bad_frames_.load());
    std::lock_guard<std::mutex> lock(queue_mutex_);
    st.add("last_error", last_error_);
  }

  diagnostic_updater::Updater updater_;
  std::unique_ptr<mcl::calib::ViewCollector> collector_;
  std::mutex collector_mutex_, queue_mutex_;
  std::condition_variable queue_cv_;
  sensor_msgs::ImageConstPtr pending_;
  bool stop_ = false;
  std::atomic<int> dropped_{0}, bad_frames_{0};
  std::string last_error_;
  std::string camera_name_;
  double max_rms_px_ = 1.0;  // guarded by collector_mutex_
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<Config>> reconfigure_;
  ros::Publisher progress_pub_;
  ros::ServiceClient set_info_;
  ros::Subscriber image_sub_;
  ros::ServiceServer service_;
  ros::WallTimer timer_;
  std::thread worker_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "intrinsic_calibrator");
  ros::NodeHandle nh, pnh("~");
  try {
    IntrinsicCalibratorNode node(nh, pnh);
    ros::AsyncSpinner spinner(2);  // the service may take a second; images keep flowing meanwhile
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("intrinsic_calibrator: %s", e.what());
    return 1;
  }
  return 0;
}
