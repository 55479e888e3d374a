#include "multicam_localization/geometry/camera_rig.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace mcl::geometry {
namespace {

std::vector<double> numbers(const YAML::Node& node, const std::string& what, size_t expected) {
  if (!node || !node.IsSequence() || node.size() != expected)
    throw std::runtime_error(what + " must be a list of " + std::to_string(expected) + " numbers");
  std::vector<double> v;
  for (const auto& x : node) {
    try {
      v.push_back(x.as<double>());
    } catch (const YAML::Exception&) {
      throw std::runtime_error(what + " holds a non-number");
    }
    if (!std::isfinite(v.back())) throw std::runtime_error(what + " holds a non-finite number");
  }
  return v;
}

std::string join_path(const std::string& dir, const std::string& path) {
  if (path.empty() || path[0] == '/' || dir.empty()) return path;
  return dir + "/" + path;
}

}  // namespace

std::vector<RigCamera> parse_camera_rig_yaml(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("camera rig YAML does not parse: ") + e.what());
  }
  const YAML::Node cams = root["cameras"];
  if (!cams || !cams.IsSequence() || cams.size() == 0)
    throw std::runtime_error("camera rig YAML needs a non-empty list 'cameras' (see mcloc triangulate --help)");
  std::vector<RigCamera> rig;
  for (size_t i = 0; i < cams.size(); ++i) {
    const YAML::Node c = cams[i];
    std::string where = "camera rig YAML, cameras[" + std::to_string(i) + "]";
    if (!c["name"]) throw std::runtime_error(where + ": missing 'name'");
    RigCamera rc;
    rc.view.name = c["name"].as<std::string>();
    where += " (" + rc.view.name + ")";
    rc.frame_id = c["frame_id"] ? c["frame_id"].as<std::string>() : rc.view.name + "_optical";
    try {
      if (c["camera_info"]) {
        rc.calibration = camera::read_camera_info_file(join_path(base_dir, c["camera_info"].as<std::string>()));
      } else if (c["calibration"]) {
        YAML::Emitter out;
        out << c["calibration"];
        rc.calibration = camera::parse_camera_info_yaml(out.c_str());
      } else {
        throw std::runtime_error("needs 'camera_info' (a camera_info YAML path) or an inline 'calibration'");
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
    const std::string invalid = rc.calibration.validate();
    if (!invalid.empty()) throw std::runtime_error(where + ": calibration invalid: " + invalid);
    rc.view.camera = rc.calibration.pinhole();
    const YAML::Node pose = c["T_map_camera"];
    if (!pose) throw std::runtime_error(where + ": missing 'T_map_camera' {translation, rotation}");
    try {
      const auto t = numbers(pose["translation"], "translation", 3);
      const auto q = numbers(pose["rotation"], "rotation (quaternion x y z w)", 4);
      Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
      if (std::abs(quat.norm() - 1.0) > 1e-3)
        throw std::runtime_error("rotation quaternion is not unit (norm " + std::to_string(quat.norm()) + ")");
      rc.view.T_map_camera = make_transform(quat.normalized().toRotationMatrix(), {t[0], t[1], t[2]});
      if (c["pose_covariance"]) {
        const auto cov = numbers(c["pose_covariance"], "pose_covariance", 36);
        for (int r = 0; r < 6; ++r)
          for (int k = 0; k < 6; ++k) rc.view.pose_covariance(r, k) = cov[r * 6 + k];
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": T_map_camera: " + e.what());
    }
    rig.push_back(rc);
  }
  return rig;
}

std::vector<RigCamera> read_camera_rig_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read camera rig file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  const auto slash = path.find_last_of('/');
  return parse_camera_rig_yaml(ss.str(), slash == std::string::npos ? "." : path.substr(0, slash));
}

std::string camera_rig_to_yaml(const std::vector<RigCamera>& rig) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& rc : rig) {
    const Eigen::Quaterniond q(rc.view.T_map_camera.linear());
    const Eigen::Vector3d t = rc.view.T_map_camera.translation();
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << rc.view.name;
    out << YAML::Key << "frame_id" << YAML::Value << rc.frame_id;
    out << YAML::Key << "calibration" << YAML::Value << YAML::Load(camera::camera_info_to_yaml(rc.calibration));
    out << YAML::Key << "T_map_camera" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "translation" << YAML::Value << YAML::Flow << std::vector<double>{t.x(), t.y(), t.z()};
    out << YAML::Key << "rotation" << YAML::Value << YAML::Flow << std::vector<double>{q.x(), q.y(), q.z(), q.w()};
    out << YAML::EndMap;
    if (!rc.view.pose_covariance.isZero(0.0)) {
      std::vector<double> cov;
      for (int r = 0; r < 6; ++r)
        for (int k = 0; k < 6; ++k) cov.push_back(rc.view.pose_covariance(r, k));
      out << YAML::Key << "pose_covariance" << YAML::Value << YAML::Flow << cov;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void write_camera_rig_file(const std::string& path, const std::vector<RigCamera>& rig) {
  io::write_file_atomically(path, camera_rig_to_yaml(rig));
}

std::vector<CameraView> views_of(const std::vector<RigCamera>& rig) {
  std::vector<CameraView> views;
  for (const auto& rc : rig) views.push_back(rc.view);
  return views;
}

}  // namespace mcl::geometry
