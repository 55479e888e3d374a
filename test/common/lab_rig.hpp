// A 4..n-camera rig around the lab centre with a realistic calibration, and exact blob observations
// of a point: shared by the rig-file and the observation-to-fix tests.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace mcl::test {

using geometry::invert;
using geometry::look_at;
using geometry::RigCamera;

inline mcl::camera::CameraCalibration lab_calibration(const std::string& name) {
  mcl::camera::CameraCalibration c;
  c.camera_name = name;
  c.width = 1280;
  c.height = 720;
  c.K << 910, 0, 641.2, 0, 905, 358.7, 0, 0, 1;
  c.D = {-0.11, 0.04, 0.0008, -0.0004, 0.0};
  c.set_monocular_projection();
  return c;
}

inline std::vector<RigCamera> lab_rig(int n) {
  std::vector<RigCamera> rig;
  const Eigen::Vector3d centre(3.0, 2.5, 0.3);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.4;
    RigCamera rc;
    rc.calibration = lab_calibration("cam" + std::to_string(i + 1));
    rc.view.name = rc.calibration.camera_name;
    rc.view.camera = rc.calibration.pinhole();
    rc.frame_id = rc.view.name + "_optical";
    rc.view.T_map_camera = look_at(centre + Eigen::Vector3d(3.4 * std::cos(a), 3.4 * std::sin(a), 2.1), centre);
    rig.push_back(rc);
  }
  return rig;
}

inline mcl::detect::ObservationSet observe(const RigCamera& rc, const Eigen::Vector3d& X, double stamp_s) {
  mcl::detect::ObservationSet s;
  s.stamp_s = stamp_s;
  s.camera_name = rc.view.name;
  s.frame_id = rc.frame_id;
  s.image_width = 1280;
  s.image_height = 720;
  s.detector = "blob";
  mcl::detect::Observation o;
  o.class_name = "orange";
  o.pixel = *rc.view.camera.project(invert(rc.view.T_map_camera) * X);
  o.covariance_px2 = Eigen::Matrix2d::Identity() * 0.25;
  s.observations.push_back(o);
  return s;
}

}  // namespace mcl::test
