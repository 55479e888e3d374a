// intrinsic_calibrator: collects chessboard views from a camera's image_raw (on a worker thread, so
// the image callback never blocks), publishes progress on ~progress and in the log, and on
// ~calibrate computes, checks and stores the calibration through the camera's set_camera_info.
// Thresholds and calibration options: dynamic_reconfigure (cfg/IntrinsicCalibrator.cfg), whose
// initial values are the node's private parameters of the same names.
#include "body_nodelet.hpp"
#include "intrinsic_calibration.hpp"
#include "multicam_localization/calib/intrinsic_report.hpp"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/SetCameraInfo.h>

#include <pluginlib/class_list_macros.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace mcl::nodelets {

class IntrinsicCalibrator {
 public:
  IntrinsicCalibrator(ros::NodeHandle& nh, ros::NodeHandle& pnh) : updater_(nh, pnh, pnh.getNamespace()) {
    const auto board =
        calib::BoardSpec::parse(pnh.param<std::string>("board", "9x6"), pnh.param("square_size_m", 0.025));
    camera_name_ = pnh.param<std::string>("camera_name", "camera");
    collector_ = std::make_unique<calib::ViewCollector>(board, calib::IntrinsicOptions{});
    // Calls reconfigure() at once with the private parameters (or the .cfg defaults).
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<Config>>(reconfigure_mutex_, pnh);
    reconfigure_->setCallback([this](Config& c, uint32_t) { reconfigure(c); });

    progress_pub_ = pnh.advertise<diagnostic_msgs::DiagnosticStatus>("progress", 1, true);
    set_info_ = nh.serviceClient<sensor_msgs::SetCameraInfo>("set_camera_info");
    image_sub_ = nh.subscribe("image_raw", 2, &IntrinsicCalibrator::on_image, this);
    service_ = pnh.advertiseService("calibrate", &IntrinsicCalibrator::on_calibrate, this);
    updater_.setHardwareID(camera_name_);
    updater_.add("intrinsic calibration", this, &IntrinsicCalibrator::diagnose);
    timer_ = nh.createWallTimer(ros::WallDuration(pnh.param("progress_period_s", 2.0)),
                                [this](const ros::WallTimerEvent&) { report(); });
    worker_ = std::thread([this] { work(); });
  }
  ~IntrinsicCalibrator() {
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
    const auto settings = intrinsic_calibrator_params_from_config(c);
    std::lock_guard<std::mutex> lock(collector_mutex_);
    collector_->set_options(settings.options, settings.collector);
    max_rms_px_ = settings.max_rms_px;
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
        if (collector_->add_frame(grey) == calib::FrameVerdict::kAdded) {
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
    progress_pub_.publish(to_progress_msg(p, camera_name_));
    ROS_INFO("intrinsic_calibrator: %s", calib::describe_progress(p).c_str());
    updater_.update();
  }

  bool on_calibrate(multicam_localization::CalibrateIntrinsics::Request& req,
                    multicam_localization::CalibrateIntrinsics::Response& res) {
    calib::IntrinsicResult result;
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
    fill_intrinsics_response(result, res);
    const std::string rejection = calib::intrinsic_rejection(result, max_rms_px);
    if (!rejection.empty()) {
      res.success = false;
      res.message = rejection;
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
                  " px" + (req.save ? ", saved through " + set_info_.getService() : ", not saved") +
                  calib::warnings_suffix(result);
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
  std::unique_ptr<calib::ViewCollector> collector_;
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

// Concurrent callbacks: the calibrate service may take a second, and images keep flowing meanwhile.
class IntrinsicCalibratorNodelet : public BodyNodelet<IntrinsicCalibrator, Callbacks::kConcurrent> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::IntrinsicCalibratorNodelet, nodelet::Nodelet)
