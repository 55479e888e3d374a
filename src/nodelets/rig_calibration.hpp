// The extrinsic_calibrator's rig mode: ~calibrate_rig (srv/CalibrateRig: start / stop / cancel)
// collects board views from every configured camera's image_raw while someone waves the board,
// publishes ~progress (msg/RigCalibrationProgress) at 1 Hz, and on stop solves the rig
// (calib/rig_collector.hpp), anchors it to map with the reference file's targets seen by
// ~rig_anchor_camera's latest image, saves the extrinsics file atomically (previous kept as .bak)
// and publishes tf_static through the node's broadcaster.
#pragma once

#include "extrinsic_calibration.hpp"
#include "multicam_localization/CalibrateRig.h"
#include "multicam_localization/calib/rig_collector.hpp"

#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace mcl::nodelets {

struct RigCalibrationOptions {
  std::vector<std::string> cameras;   // the node's ~cameras
  std::string target;                 // ~rig_target (calib/rig_target.hpp spec)
  double sync_window_s = 0.02;        // ~rig_sync_window_s: views within this of each other are one instant
  double max_rate_hz = 5.0;           // ~rig_max_rate_hz: frames per camera and second that are searched
  std::string anchor_camera;          // ~rig_anchor_camera (default: the first camera); "" in ~rig_anchor: none
  bool anchor = true;                 // ~rig_anchor
  bool calibrate_intrinsics = false;  // ~rig_calibrate_intrinsics: refine each camera_info in the adjustment
  std::string extrinsics_file, reference_file, tags_file;
  calib::ExtrinsicInputs inputs;
};
// The node's options plus the ~rig_* parameters. Throws std::invalid_argument naming a bad one.
RigCalibrationOptions rig_calibration_options_from_params(const ros::NodeHandle& pnh,
                                                          const ExtrinsicCalibratorOptions& base);

class RigCalibrationService {
 public:
  RigCalibrationService(ros::NodeHandle& nh, ros::NodeHandle& pnh, RigCalibrationOptions options,
                        tf2_ros::StaticTransformBroadcaster& broadcaster);

 private:
  bool on_service(multicam_localization::CalibrateRig::Request& req,
                  multicam_localization::CalibrateRig::Response& res);
  bool start(multicam_localization::CalibrateRig::Response& res);
  bool stop(multicam_localization::CalibrateRig::Response& res);  // solve, anchor, save and publish
  geometry::Transform anchor_transform(const calib::RigSolution& sol,
                                       const sensor_msgs::ImageConstPtr& anchor_image) const;
  /// The solved cameras as map-frame rig entries and report rows; their names, views and RMS into res.
  void add_solved_cameras(const calib::RigSolution& sol, const geometry::Transform& T_map_ref,
                          const std::vector<sensor_msgs::CameraInfoConstPtr>& infos,
                          std::vector<geometry::RigCamera>& rig, std::vector<calib::ExtrinsicReport>& report,
                          multicam_localization::CalibrateRig::Response& res) const;
  /// The service's answer after a save: what was calibrated, how well, how anchored, and the errors.
  std::string solved_message(const calib::RigSolution& sol, size_t calibrated) const;
  bool fail(multicam_localization::CalibrateRig::Response& res, const std::string& message);
  void on_image(size_t camera, const sensor_msgs::ImageConstPtr& msg);
  void publish_progress();

  ros::NodeHandle nh_;
  RigCalibrationOptions opt_;
  tf2_ros::StaticTransformBroadcaster& broadcaster_;
  std::mutex mutex_;
  std::unique_ptr<calib::RigCollector> collector_;
  ros::Time started_;
  std::vector<ros::Subscriber> image_subs_, info_subs_;
  std::vector<sensor_msgs::CameraInfoConstPtr> infos_;
  std::vector<sensor_msgs::ImageConstPtr> latest_;
  std::vector<ros::Time> last_searched_;
  ros::ServiceServer service_;
  ros::Publisher progress_pub_;
  ros::WallTimer timer_;
};

}  // namespace mcl::nodelets
