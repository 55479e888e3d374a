// mcloc project: project 3D points through a calibrated camera (with its distortion).
#include "command.hpp"

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"

#include <Eigen/Core>

#include <sstream>

namespace {

Eigen::Vector3d parse_vec3(const std::string& text, const std::string& option) {
  Eigen::Vector3d v;
  std::stringstream ss(text);
  std::string part;
  int i = 0;
  while (std::getline(ss, part, ',')) {
    if (i >= 3) break;
    try {
      v[i++] = std::stod(part);
    } catch (const std::exception&) {
      throw mcl::tools::UsageError("--" + option + " expects x,y,z numbers, got '" + text + "'");
    }
  }
  if (i != 3)
    throw mcl::tools::UsageError("--" + option + " expects three comma-separated numbers, got '" + text + "'");
  return v;
}

int run_project(const mcl::tools::ParsedArgs& args) {
  const auto calib = mcl::camera::read_camera_info_file(args.require("camera"));
  const auto camera = calib.pinhole();
  const nlohmann::json input = mcl::tools::read_json_file(args.require("points"));
  const nlohmann::json& points = input.is_object() ? input.at("points") : input;
  if (!points.is_array())
    throw std::runtime_error("points file must hold an array of [x, y, z] (or {\"points\": [...]})");

  // p_camera = R(rvec) * p_world + tvec, OpenCV's convention for cv::projectPoints.
  const Eigen::Vector3d rvec = args.has("rvec") ? parse_vec3(args.get("rvec"), "rvec") : Eigen::Vector3d::Zero();
  const Eigen::Vector3d tvec = args.has("tvec") ? parse_vec3(args.get("tvec"), "tvec") : Eigen::Vector3d::Zero();
  const auto T_camera_world = mcl::geometry::make_transform(mcl::geometry::rotation_from_rodrigues(rvec), tvec);

  nlohmann::json pixels = nlohmann::json::array();
  int visible = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    if (!p.is_array() || p.size() != 3) throw std::runtime_error("point " + std::to_string(i) + " is not [x, y, z]");
    const Eigen::Vector3d p_camera =
        T_camera_world * Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    const auto uv = camera.project(p_camera);
    nlohmann::json entry;
    if (uv) {
      const bool inside = camera.in_image(*uv);
      visible += inside ? 1 : 0;
      entry = {{"u_px", uv->x()}, {"v_px", uv->y()}, {"depth_m", p_camera.z()}, {"in_image", inside}};
    } else {
      entry = {{"u_px", nullptr}, {"v_px", nullptr}, {"depth_m", p_camera.z()}, {"in_image", false}};
    }
    pixels.push_back(entry);
  }
  mcl::tools::emit(
      args, {{"camera_name", calib.camera_name}, {"points", points.size()}, {"in_image", visible}, {"pixels", pixels}});
  return 0;
}

MCLOC_COMMAND({"project",
               "project 3D points through a camera_info calibration (pinhole + distortion)",
               "--camera cam.yaml --points pts.json [--rvec rx,ry,rz] [--tvec tx,ty,tz] [--json]",
               {{"camera", "cam.yaml", "camera_info YAML (camera_info_manager format)"},
                {"points", "pts.json", "JSON array of [x, y, z] points (camera frame unless --rvec/--tvec)"},
                {"rvec", "rx,ry,rz", "Rodrigues rotation world->camera (OpenCV convention)"},
                {"tvec", "tx,ty,tz", "translation world->camera in metres"}},
               run_project});

}  // namespace
