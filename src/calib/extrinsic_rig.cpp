#include "multicam_localization/calib/extrinsic_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mcl::calib {

ReferencePoints read_reference_and_tags(const std::string& reference_file, const std::string& tags_file) {
  ReferencePoints reference;
  try {
    reference = read_reference_points_file(reference_file);
  } catch (const std::exception& e) {
    throw std::runtime_error("reference points file '" + reference_file + "': " + e.what());
  }
  if (tags_file.empty()) return reference;
  try {
    for (const auto& t : read_tag_poses_file(tags_file)) reference.tags.push_back(t);
  } catch (const std::exception& e) {
    throw std::runtime_error("tags file '" + tags_file + "': " + e.what());
  }
  return reference;
}

std::optional<std::vector<size_t>> select_cameras(const std::vector<std::string>& configured,
                                                  const std::vector<std::string>& requested) {
  std::vector<size_t> chosen;
  for (size_t i = 0; i < configured.size(); ++i) {
    if (requested.empty() || std::find(requested.begin(), requested.end(), configured[i]) != requested.end()) {
      chosen.push_back(i);
    }
  }
  if (chosen.size() != (requested.empty() ? configured.size() : requested.size())) return std::nullopt;
  return chosen;
}

void RigCalibration::add(const std::string& name, const std::string& frame_id, const camera::CameraCalibration& calib,
                         CameraSolution solution) {
  geometry::RigCamera rc;
  rc.calibration = calib;
  if (rc.calibration.camera_name.empty()) rc.calibration.camera_name = name;
  rc.frame_id = frame_id;
  rc.view.name = name;
  rc.view.camera = calib.pinhole();
  rc.view.T_map_camera = solution.pose.T_map_camera();
  rc.view.pose_covariance = solution.pose.map_pose_covariance;
  rig.push_back(rc);
  report.push_back({name, solution.pose.rms_px, static_cast<int>(solution.points_map.size()), solution.method,
                    std::sqrt(std::max(0.0, solution.pose.centre_covariance.trace()))});
  for (const auto& note : solution.notes) notes.push_back(name + ": " + note);
  solutions.push_back(std::move(solution));
}

void RigCalibration::refine_jointly(const BaOptions& options) {
  std::vector<camera::CameraCalibration> calibs;
  std::vector<std::string> names;
  for (const auto& c : rig) calibs.push_back(c.calibration), names.push_back(c.view.name);
  const auto ba = refine_solutions_jointly(solutions, calibs, names, options);
  for (size_t k = 0; k < rig.size(); ++k) {
    rig[k].view.T_map_camera = geometry::invert(ba.cameras[k].T_camera_map);
    report[k].rms_px = ba.camera_rms_px[k];
    report[k].method += "+joint";
  }
}

bool RigCalibration::cameras_share_targets() const {
  for (size_t a = 0; a < solutions.size(); ++a)
    for (size_t b = a + 1; b < solutions.size(); ++b)
      for (const auto& p : solutions[a].points_map)
        for (const auto& q : solutions[b].points_map)
          if ((p - q).norm() < 1e-9) return true;
  return false;
}

namespace {
std::string fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}
}  // namespace

std::string RigCalibration::rms_problem(const CalibrationBounds& bounds) const {
  for (const auto& r : report) {
    if (!(r.rms_px <= bounds.max_rms_px)) {
      return r.camera + ": reprojection RMS " + fixed(r.rms_px, 3) + " px exceeds ~max_rms_px " +
             fixed(bounds.max_rms_px, 3) +
             " px: check its intrinsics (camera_info) and the reference point coordinates; the floor board or"
             " AprilTags (method all) give sharper targets than colour blobs";
    }
  }
  return "";
}

std::vector<std::string> RigCalibration::quality_warnings(const CalibrationBounds& bounds) const {
  std::vector<std::string> out;
  for (const auto& r : report) {
    if (r.centre_sd_m > bounds.max_centre_sd_m) {
      out.push_back(
          r.camera + ": centre sd " + fixed(r.centre_sd_m * 1e3, 1) + " mm exceeds ~max_centre_sd_m " +
          fixed(bounds.max_centre_sd_m * 1e3, 1) + " mm (" + std::to_string(r.points) + " points by " + r.method +
          "): fixes through it will be off by about as much; add the floor board or AprilTags"
          " this camera sees to the reference file (method all), or more reference points spread over its view");
    }
  }
  if (reference_fit.from_distances && reference_fit.rms_m > bounds.max_reference_fit_m) {
    out.push_back("the distance matrix fits the reference points to " + fixed(reference_fit.rms_m * 1e3, 1) +
                  " mm RMS (largest " + fixed(reference_fit.max_m * 1e3, 1) + " mm), over ~max_reference_fit_m " +
                  fixed(bounds.max_reference_fit_m * 1e3, 1) +
                  " mm: re-measure the distances of the row that stands out");
  }
  return out;
}

double RigCalibration::rms_px() const {
  double sq = 0;
  int n = 0;
  for (const auto& r : report) {
    sq += r.rms_px * r.rms_px * r.points;
    n += r.points;
  }
  return n ? std::sqrt(sq / n) : 0.0;
}

}  // namespace mcl::calib
