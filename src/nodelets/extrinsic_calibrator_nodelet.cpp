// extrinsic_calibrator: for each configured camera, keeps the latest image and camera_info; on
// ~calibrate detects the reference points, the floor board and/or the AprilTags of the reference
// file (method points, board, tags or all), solves PnP, refines all cameras jointly (when they
// share targets, or asked to), refuses a camera over ~max_rms_px, warns about an uncertain one,
// then publishes tf_static map -> <camera>_optical and saves the rig file atomically. Any failure: success=false,
// nothing published or saved.
#include "body_nodelet.hpp"
#include "extrinsic_calibration.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "rig_calibration.hpp"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <pluginlib/class_list_macros.hpp>

#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>

namespace mcl::nodelets {

struct CameraInput {
  sensor_msgs::ImageConstPtr image;
  sensor_msgs::CameraInfoConstPtr info;
  ros::Subscriber image_sub, info_sub;
};

class ExtrinsicCalibrator {
 public:
  ExtrinsicCalibrator(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : updater_(nh, pnh, pnh.getNamespace()), opt_(extrinsic_calibrator_options_from_params(pnh)) {
    cameras_.resize(opt_.cameras.size());
    for (size_t i = 0; i < cameras_.size(); ++i) {
      auto& c = cameras_[i];
      const std::string& name = opt_.cameras[i];
      c.image_sub =
          nh.subscribe<sensor_msgs::Image>(name + "/image_raw", 1, [this, i](const sensor_msgs::ImageConstPtr& m) {
            std::lock_guard<std::mutex> lock(mutex_);
            cameras_[i].image = m;
          });
      c.info_sub = nh.subscribe<sensor_msgs::CameraInfo>(name + "/camera_info", 1,
                                                         [this, i](const sensor_msgs::CameraInfoConstPtr& m) {
                                                           std::lock_guard<std::mutex> lock(mutex_);
                                                           cameras_[i].info = m;
                                                         });
    }
    // The previous calibration stays in effect until a new one succeeds.
    const std::string& file = opt_.extrinsics_file;
    if (std::filesystem::exists(file)) {
      try {
        broadcaster_.sendTransform(to_map_transforms(geometry::read_camera_rig_file(file), ros::Time::now()));
        ROS_INFO("extrinsic_calibrator: published the saved calibration %s", file.c_str());
      } catch (const std::exception& e) {
        ROS_WARN("extrinsic_calibrator: cannot load %s: %s", file.c_str(), e.what());
      }
    }
    service_ = pnh.advertiseService("calibrate", &ExtrinsicCalibrator::on_calibrate, this);
    updater_.setHardwareID("extrinsic_calibrator");
    updater_.add("extrinsic calibration", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      if (!last_error_.empty()) {
        st.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_error_);
      } else if (!last_warnings_.empty()) {
        st.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_warnings_.front());
      } else {
        st.summary(diagnostic_msgs::DiagnosticStatus::OK, calibrations_ ? "calibrated" : "ok");
      }
      for (const auto& w : last_warnings_) st.add("warning", w);
      st.add("calibrations", calibrations_);
      st.add("last_rms_px", last_rms_px_);
    });
    timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_.update(); });
    // Rig mode (~calibrate_rig): a waved board, all cameras at once.
    rig_ =
        std::make_unique<RigCalibrationService>(nh, pnh, rig_calibration_options_from_params(pnh, opt_), broadcaster_);
  }

 private:
  bool fail(multicam_localization::CalibrateExtrinsics::Response& res, const std::string& message) {
    res.success = false;
    res.message = message + " (nothing published or saved; the previous calibration stays)";
    last_error_ = message;
    ROS_WARN("extrinsic_calibrator: %s", res.message.c_str());
    return true;
  }

  // Solves each chosen camera from its newest image into cal: "" or what was wrong, naming the camera.
  std::string solve_chosen_cameras(const std::vector<size_t>& chosen, const std::string& method,
                                   const calib::ExtrinsicInputs& inputs, calib::RigCalibration& cal) {
    for (size_t i : chosen) {
      sensor_msgs::ImageConstPtr image;
      sensor_msgs::CameraInfoConstPtr info;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        image = cameras_[i].image;
        info = cameras_[i].info;
      }
      const std::string& name = opt_.cameras[i];
      if (!image) return "no image yet from " + name + "/image_raw: is the camera streaming?";
      if (!info) return "no camera_info yet from " + name + "/camera_info: calibrate its intrinsics first";
      try {
        const auto calib = ros_glue::from_camera_info_msg(*info);
        const cv::Mat bgr = cv_bridge::toCvShare(image, "bgr8")->image;
        auto sol = calib::solve_camera_from_image(method, bgr, calib, inputs);
        ROS_INFO(
            "extrinsic_calibrator: %s by %s: %d points, %d board corners, %d tag corners, RMS %.3f px, centre sd %.1f "
            "mm",
            name.c_str(), method.c_str(), sol.reference_points_used, sol.board_corners_used, sol.tag_corners_used,
            sol.pose.rms_px, std::sqrt(sol.pose.centre_covariance.trace()) * 1e3);
        for (const auto& note : sol.notes) ROS_WARN("extrinsic_calibrator: %s: %s", name.c_str(), note.c_str());
        cal.add(name, info->header.frame_id.empty() ? name + "_optical" : info->header.frame_id, calib, std::move(sol));
      } catch (const std::exception& e) {
        return name + ": " + e.what();
      }
    }
    return "";
  }

  bool on_calibrate(multicam_localization::CalibrateExtrinsics::Request& req,
                    multicam_localization::CalibrateExtrinsics::Response& res) {
    const std::string method = req.method.empty() ? opt_.method : req.method;
    auto inputs = opt_.inputs;
    try {
      inputs.reference = calib::read_reference_and_tags(opt_.reference_file, opt_.tags_file);
    } catch (const std::exception& e) {
      return fail(res, e.what());
    }
    const auto chosen = calib::select_cameras(opt_.cameras, req.cameras);
    if (!chosen) return fail(res, "unknown camera requested: configured are the ones in ~cameras");
    calib::RigCalibration cal;
    if (const std::string problem = solve_chosen_cameras(*chosen, method, inputs, cal); !problem.empty())
      return fail(res, problem);
    cal.reference_fit = {inputs.reference.from_distances, inputs.reference.fit_rms_m, inputs.reference.fit_max_m};
    if (cal.reference_fit.from_distances) {
      ROS_INFO("extrinsic_calibrator: distance matrix fit %.1f mm RMS, largest residual %.1f mm",
               cal.reference_fit.rms_m * 1e3, cal.reference_fit.max_m * 1e3);
    }
    // All cameras in one bundle adjustment over the same (fixed) targets, robust loss.
    const bool refine = req.refine_jointly || (opt_.refine_jointly && cal.cameras_share_targets());
    if (refine) {
      try {
        cal.refine_jointly();
      } catch (const std::exception& e) {
        return fail(res, std::string("joint refinement: ") + e.what());
      }
    }
    if (const std::string problem = cal.rms_problem(opt_.bounds); !problem.empty()) return fail(res, problem);
    const auto warnings = cal.quality_warnings(opt_.bounds);
    try {
      calib::write_extrinsics_file(opt_.extrinsics_file, cal.rig, cal.report, cal.reference_fit);
    } catch (const std::exception& e) {
      return fail(res, "cannot save " + opt_.extrinsics_file + ": " + e.what());
    }
    const ros::Time now = ros::Time::now();
    broadcaster_.sendTransform(to_map_transforms(cal.rig, now));
    fill_extrinsics_response(cal, method, refine, warnings, opt_.extrinsics_file, now, res);
    for (const auto& w : warnings) ROS_WARN("extrinsic_calibrator: %s", w.c_str());
    last_error_.clear();
    last_warnings_ = warnings;
    last_rms_px_ = res.rms_px;
    ++calibrations_;
    ROS_INFO("extrinsic_calibrator: %s", res.message.c_str());
    return true;
  }

  diagnostic_updater::Updater updater_;
  tf2_ros::StaticTransformBroadcaster broadcaster_;
  const ExtrinsicCalibratorOptions opt_;
  std::mutex mutex_;
  std::vector<CameraInput> cameras_;
  std::string last_error_;
  std::vector<std::string> last_warnings_;
  double last_rms_px_ = 0.0;
  int calibrations_ = 0;
  ros::ServiceServer service_;
  ros::WallTimer timer_;
  std::unique_ptr<RigCalibrationService> rig_;
};

// Concurrent callbacks: a calibration takes seconds, and images keep arriving meanwhile.
class ExtrinsicCalibratorNodelet : public BodyNodelet<ExtrinsicCalibrator, Callbacks::kConcurrent> {};

}  // namespace mcl::nodelets

PLUGINLIB_EXPORT_CLASS(mcl::nodelets::ExtrinsicCalibratorNodelet, nodelet::Nodelet)
