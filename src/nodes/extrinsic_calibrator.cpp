// extrinsic_calibrator: for each configured camera, keeps the latest image and camera_info; on
// ~calibrate detects the reference points, the floor board and/or the AprilTags of the reference
// file (method points, board, tags or all), solves PnP, optionally refines all cameras jointly,
// checks every result, then publishes tf_static map -> <camera>_optical and saves the rig file
// atomically. Any failure: success=false, nothing published or saved.
#include "multicam_localization/calib/extrinsic_pipeline.hpp"
#include "multicam_localization/ros/conversions.hpp"
#include "multicam_localization/CalibrateExtrinsics.h"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>

namespace {

struct CameraInput {
  std::string name;
  sensor_msgs::ImageConstPtr image;
  sensor_msgs::CameraInfoConstPtr info;
  ros::Subscriber image_sub, info_sub;
};

class ExtrinsicCalibratorNode {
 public:
  ExtrinsicCalibratorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : updater_(nh, pnh) {
    std::vector<std::string> names;
    if (!pnh.getParam("cameras", names) || names.empty()) {
      throw std::invalid_argument("~cameras must list the camera names (their <name>/image_raw and <name>/camera_info)");
    }
    method_ = pnh.param<std::string>("method", "all");
    const auto& methods = mcl::calib::extrinsic_methods();
    if (std::find(methods.begin(), methods.end(), method_) == methods.end()) {
      throw std::invalid_argument("~method '" + method_ + "' is not one of points, board, tags, all");
    }
    reference_file_ = pnh.param<std::string>("reference_points_file", "");
    tags_file_ = pnh.param<std::string>("tags_file", "");
    inputs_.tags = mcl::calib::default_tag_params();
    inputs_.tags.family = pnh.param<std::string>("tag_family", inputs_.tags.family);
    mcl::detect::validate(inputs_.tags);
    inputs_.board_corner_sigma_px = pnh.param("board_corner_sigma_px", inputs_.board_corner_sigma_px);
    inputs_.tag_corner_sigma_px = pnh.param("tag_corner_sigma_px", inputs_.tag_corner_sigma_px);
    extrinsics_file_ = pnh.param<std::string>("extrinsics_file", "extrinsics.yaml");
    max_rms_px_ = pnh.param("max_rms_px", 2.0);
    inputs_.max_numbering_rms_px = pnh.param("max_numbering_rms_px", 3.0);
    inputs_.blobs = mcl::calib::default_reference_blob_params();
    std::vector<int> hsv;
    if (pnh.getParam("hsv", hsv)) {
      if (hsv.size() != 6) throw std::invalid_argument("~hsv must be [hmin, hmax, smin, smax, vmin, vmax]");
      inputs_.blobs.classes[0] = {0, "reference", hsv[0], hsv[1], hsv[2], hsv[3], hsv[4], hsv[5]};
    }
    inputs_.blobs.min_area_px2 = pnh.param("min_blob_area_px2", inputs_.blobs.min_area_px2);
    cameras_.resize(names.size());
    for (size_t i = 0; i < names.size(); ++i) {
      auto& c = cameras_[i];
      c.name = names[i];
      c.image_sub = nh.subscribe<sensor_msgs::Image>(c.name + "/image_raw", 1, [this, i](const sensor_msgs::ImageConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        cameras_[i].image = m;
      });
      c.info_sub = nh.subscribe<sensor_msgs::CameraInfo>(c.name + "/camera_info", 1, [this, i](const sensor_msgs::CameraInfoConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        cameras_[i].info = m;
      });
    }
    // The previous calibration stays in effect until a new one succeeds.
    if (std::filesystem::exists(extrinsics_file_)) {
      try {
        publish(mcl::geometry::read_camera_rig_file(extrinsics_file_));
        ROS_INFO("extrinsic_calibrator: published the saved calibration %s", extrinsics_file_.c_str());
      } catch (const std::exception& e) {
        ROS_WARN("extrinsic_calibrator: cannot load %s: %s", extrinsics_file_.c_str(), e.what());
      }
    }
    service_ = pnh.advertiseService("calibrate", &ExtrinsicCalibratorNode::on_calibrate, this);
    updater_.setHardwareID("extrinsic_calibrator");
    updater_.add("extrinsic calibration", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      st.summary(last_error_.empty() ? 0 : 1, last_error_.empty() ? "ok" : last_error_);
      st.add("calibrations", calibrations_);
      st.add("last_rms_px", last_rms_px_);
    });
    timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_.update(); });
  }

 private:
  void publish(const std::vector<mcl::geometry::RigCamera>& rig) {
    std::vector<geometry_msgs::TransformStamped> tfs;
    for (const auto& c : rig) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time::now();
      t.header.frame_id = "map";
      t.child_frame_id = c.frame_id;
      t.transform = mcl::ros_glue::to_transform_msg(c.view.T_map_camera);
      tfs.push_back(t);
    }
    broadcaster_.sendTransform(tfs);
  }

  bool fail(multicam_localization::CalibrateExtrinsics::Response& res, const std::string& message) {
    res.success = false;
    res.message = message + " (nothing published or saved; the previous calibration stays)";
    last_error_ = message;
    ROS_WARN("extrinsic_calibrator: %s", res.message.c_str());
    return true;
  }

  bool on_calibrate(multicam_localization::CalibrateExtrinsics::Request& req,
                    multicam_localization::CalibrateExtrinsics::Response& res) {
    const std::string method = req.method.empty() ? method_ : req.method;
    try {
      inputs_.reference = mcl::calib::read_reference_points_file(reference_file_);
    } catch (const std::exception& e) {
      return fail(res, "reference points file '" + reference_file_ + "': " + e.what());
    }
    if (!tags_file_.empty()) {
      try {
        for (const auto& t : mcl::calib::read_tag_poses_file(tags_file_)) inputs_.reference.tags.push_back(t);
      } catch (const std::exception& e) {
        return fail(res, "tags file '" + tags_file_ + "': " + e.what());
      }
    }
    std::vector<size_t> chosen;
    for (size_t i = 0; i < cameras_.size(); ++i) {
      if (req.cameras.empty() || std::find(req.cameras.begin(), req.cameras.end(), cameras_[i].name) != req.cameras.end()) {
        chosen.push_back(i);
      }
    }
    if (chosen.size() != (req.cameras.empty() ? cameras_.size() : req.cameras.size())) {
      return fail(res, "unknown camera requested: configured are the ones in ~cameras");
    }
    std::vector<mcl::geometry::RigCamera> rig;
    std::vector<mcl::calib::ExtrinsicReport> report;
    std::vector<mcl::calib::CameraSolution> solutions;
    std::vector<std::string> notes;
    for (size_t i : chosen) {
      sensor_msgs::ImageConstPtr image;
      sensor_msgs::CameraInfoConstPtr info;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        image = cameras_[i].image;
        info = cameras_[i].info;
      }
      const std::string& name = cameras_[i].name;
      if (!image) return fail(res, "no image yet from " + name + "/image_raw: is the camera streaming?");
      if (!info) return fail(res, "no camera_info yet from " + name + "/camera_info: calibrate its intrinsics first");
      try {
        const auto calib = mcl::ros_glue::from_camera_info_msg(*info);
        const cv::Mat bgr = cv_bridge::toCvShare(image, "bgr8")->image;
        auto sol = mcl::calib::solve_camera_from_image(method, bgr, calib, inputs_);
        if (!(sol.pose.rms_px <= max_rms_px_)) {
          return fail(res, name + ": reprojection RMS " + std::to_string(sol.pose.rms_px) + " px exceeds ~max_rms_px " +
                               std::to_string(max_rms_px_) + ": check the intrinsics and the reference point coordinates");
        }
        mcl::geometry::RigCamera rc;
        rc.calibration = calib;
        rc.frame_id = info->header.frame_id.empty() ? name + "_optical" : info->header.frame_id;
        rc.view.name = name;
        rc.view.camera = calib.pinhole();
        rc.view.T_map_camera = sol.pose.T_map_cam();
        rc.view.pose_covariance = sol.pose.map_pose_covariance;
        rig.push_back(rc);
        report.push_back({name, sol.pose.rms_px, static_cast<int>(sol.points_map.size()), sol.method});
        ROS_INFO("extrinsic_calibrator: %s by %s: %d points, %d board corners, %d tag corners, RMS %.3f px, centre sd %.1f mm",
                 name.c_str(), method.c_str(), sol.reference_points_used, sol.board_corners_used, sol.tag_corners_used,
                 sol.pose.rms_px, std::sqrt(sol.pose.centre_covariance.trace()) * 1e3);
        for (const auto& note : sol.notes) {
          ROS_WARN("extrinsic_calibrator: %s: %s", name.c_str(), note.c_str());
          notes.push_back(name + ": " + note);
        }
        solutions.push_back(std::move(sol));
      } catch (const std::exception& e) {
        return fail(res, name + ": " + e.what());
      }
    }
    if (req.refine_jointly) {
      try {
        refine(rig, report, solutions);
      } catch (const std::exception& e) {
        return fail(res, std::string("joint refinement: ") + e.what());
      }
    }
    try {
      mcl::calib::write_extrinsics_file(extrinsics_file_, rig, report);
    } catch (const std::exception& e) {
      return fail(res, "cannot save " + extrinsics_file_ + ": " + e.what());
    }
    publish(rig);
    double sq = 0;
    int n = 0;
    for (size_t k = 0; k < rig.size(); ++k) {
      res.camera_names.push_back(rig[k].view.name);
      res.camera_rms_px.push_back(report[k].rms_px);
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time::now();
      t.header.frame_id = "map";
      t.child_frame_id = rig[k].frame_id;
      t.transform = mcl::ros_glue::to_transform_msg(rig[k].view.T_map_camera);
      res.transforms.push_back(t);
      geometry_msgs::Point c;
      c.x = rig[k].view.T_map_camera.translation().x();
      c.y = rig[k].view.T_map_camera.translation().y();
      c.z = rig[k].view.T_map_camera.translation().z();
      res.camera_centers.push_back(c);
      sq += report[k].rms_px * report[k].rms_px * report[k].points;
      n += report[k].points;
    }
    res.rms_px = n ? std::sqrt(sq / n) : 0.0;
    res.success = true;
    res.message = "calibrated " + std::to_string(rig.size()) + " camera(s) by " + method + ", RMS " +
                  std::to_string(res.rms_px) + " px; saved " + extrinsics_file_;
    for (const auto& note : notes) res.message += "; " + note;
    last_error_.clear();
    last_rms_px_ = res.rms_px;
    ++calibrations_;
    ROS_INFO("extrinsic_calibrator: %s", res.message.c_str());
    return true;
  }

  // All cameras in one bundle adjustment over the same (fixed) targets, robust loss.
  static void refine(std::vector<mcl::geometry::RigCamera>& rig, std::vector<mcl::calib::ExtrinsicReport>& report,
                     const std::vector<mcl::calib::CameraSolution>& solutions) {
    std::vector<mcl::camera::CameraCalibration> calibs;
    std::vector<std::string> names;
    for (const auto& c : rig) calibs.push_back(c.calibration), names.push_back(c.view.name);
    const auto ba = mcl::calib::refine_solutions_jointly(solutions, calibs, names);
    for (size_t k = 0; k < rig.size(); ++k) {
      rig[k].view.T_map_camera = mcl::geometry::invert(ba.cameras[k].T_cam_map);
      report[k].rms_px = ba.camera_rms_px[k];
      report[k].method += "+joint";
    }
  }

  diagnostic_updater::Updater updater_;
  tf2_ros::StaticTransformBroadcaster broadcaster_;
  std::mutex mutex_;
  std::vector<CameraInput> cameras_;
  mcl::calib::ExtrinsicInputs inputs_;
  std::string method_, reference_file_, tags_file_, extrinsics_file_, last_error_;
  double max_rms_px_ = 2.0, last_rms_px_ = 0.0;
  int calibrations_ = 0;
  ros::ServiceServer service_;
  ros::WallTimer timer_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "extrinsic_calibrator");
  ros::NodeHandle nh, pnh("~");
  try {
    ExtrinsicCalibratorNode node(nh, pnh);
    ros::AsyncSpinner spinner(2);
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("extrinsic_calibrator: %s", e.what());
    return 1;
  }
  return 0;
}
