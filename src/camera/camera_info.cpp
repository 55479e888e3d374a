#include "multicam_localization/camera/camera_info.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <yaml-cpp/yaml.h>
#include <Eigen/LU>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace mcl::camera {
namespace {

std::vector<double> read_matrix(const YAML::Node& root, const std::string& key, int rows, int cols) {
  const YAML::Node node = root[key];
  if (!node) throw std::runtime_error("camera_info YAML: missing key '" + key + "'");
  const YAML::Node data = node["data"];
  if (!data || !data.IsSequence()) throw std::runtime_error("camera_info YAML: '" + key + "' has no 'data' list");
  if (rows > 0 && node["rows"] && node["rows"].as<int>() != rows) {
    throw std::runtime_error("camera_info YAML: '" + key + "' must have rows: " + std::to_string(rows));
  }
  if (cols > 0 && node["cols"] && node["cols"].as<int>() != cols) {
    throw std::runtime_error("camera_info YAML: '" + key + "' must have cols: " + std::to_string(cols));
  }
  std::vector<double> values;
  for (const auto& v : data) values.push_back(v.as<double>());
  if (rows > 0 && cols > 0 && values.size() != static_cast<size_t>(rows * cols)) {
    throw std::runtime_error("camera_info YAML: '" + key + "' has " + std::to_string(values.size()) +
                             " values, expected " + std::to_string(rows * cols));
  }
  return values;
}

template <int R, int C>
Eigen::Matrix<double, R, C> to_matrix(const std::vector<double>& v) {
  Eigen::Matrix<double, R, C> m;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) m(r, c) = v[r * C + c];
  return m;
}

void emit_matrix(std::ostream& out, const std::string& key, int rows, int cols, const double* row_major) {
  out << key << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: [";
  for (int i = 0; i < rows * cols; ++i) out << (i ? ", " : "") << row_major[i];
  out << "]\n";
}

}  // namespace

void CameraCalibration::set_monocular_projection() {
  P.setZero();
  P.leftCols<3>() = K;
}

PinholeCamera CameraCalibration::pinhole() const {
  return PinholeCamera(K, Distortion::from_vector(distortion_model_from_name(distortion_model), D), width, height);
}

std::string CameraCalibration::validate() const {
  if (width <= 0 || height <= 0) return "image_width and image_height must be positive";
  if (!K.allFinite() || !R.allFinite() || !P.allFinite())
    return "camera_matrix, rectification_matrix and projection_matrix must be finite";
  if (K(0, 0) <= 0 || K(1, 1) <= 0 || K(2, 2) != 1.0) return "camera_matrix must have fx, fy > 0 and K[2][2] = 1";
  try {
    (void)pinhole();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

CameraCalibration parse_camera_info_yaml(const std::string& yaml_text) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("camera_info YAML does not parse: ") + e.what());
  }
  if (!root.IsMap()) throw std::runtime_error("camera_info YAML: expected a mapping at the top level");
  CameraCalibration c;
  try {
    if (!root["image_width"] || !root["image_height"]) {
      throw std::runtime_error("camera_info YAML: missing image_width or image_height");
    }
    c.width = root["image_width"].as<int>();
    c.height = root["image_height"].as<int>();
    if (root["camera_name"]) c.camera_name = root["camera_name"].as<std::string>();
    c.K = to_matrix<3, 3>(read_matrix(root, "camera_matrix", 3, 3));
    c.distortion_model =
        root["distortion_model"] ? root["distortion_model"].as<std::string>() : std::string("plumb_bob");
    c.D = root["distortion_coefficients"] ? read_matrix(root, "distortion_coefficients", 1, -1) : std::vector<double>{};
    c.R = root["rectification_matrix"] ? to_matrix<3, 3>(read_matrix(root, "rectification_matrix", 3, 3))
                                       : Eigen::Matrix3d::Identity();
    if (root["projection_matrix"]) {
      c.P = to_matrix<3, 4>(read_matrix(root, "projection_matrix", 3, 4));
    } else {
      c.set_monocular_projection();
    }
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("camera_info YAML: malformed value: ") + e.what());
  }
  if (const std::string problem = c.validate(); !problem.empty()) {
    throw std::runtime_error("camera_info YAML: " + problem);
  }
  return c;
}

CameraCalibration read_camera_info_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open camera_info file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return parse_camera_info_yaml(ss.str());
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

std::string camera_info_to_yaml(const CameraCalibration& c) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "image_width: " << c.width << "\n";
  out << "image_height: " << c.height << "\n";
  out << "camera_name: " << (c.camera_name.empty() ? std::string("camera") : c.camera_name) << "\n";
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> K = c.K;
  emit_matrix(out, "camera_matrix", 3, 3, K.data());
  out << "distortion_model: " << c.distortion_model << "\n";
  emit_matrix(out, "distortion_coefficients", 1, static_cast<int>(c.D.size()), c.D.data());
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = c.R;
  emit_matrix(out, "rectification_matrix", 3, 3, R.data());
  const Eigen::Matrix<double, 3, 4, Eigen::RowMajor> P = c.P;
  emit_matrix(out, "projection_matrix", 3, 4, P.data());
  return out.str();
}

std::string check_calibration_to_save(const CameraCalibration& c, double margin) {
  auto num = [](double v) {
    std::ostringstream out;
    out << v;
    return out.str();
  };
  if (c.width <= 0) return "image_width = " + std::to_string(c.width) + ": must be > 0";
  if (c.height <= 0) return "image_height = " + std::to_string(c.height) + ": must be > 0";
  const char* k_names[9] = {"fx", "K[0][1] (skew)", "cx", "K[1][0]", "fy", "cy", "K[2][0]", "K[2][1]", "K[2][2]"};
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(c.K(i / 3, i % 3))) return std::string("camera_matrix ") + k_names[i] + " is not finite";
  }
  if (!(c.K(0, 0) > 0)) return "camera_matrix fx = " + num(c.K(0, 0)) + ": must be > 0";
  if (!(c.K(1, 1) > 0)) return "camera_matrix fy = " + num(c.K(1, 1)) + ": must be > 0";
  if (c.K(1, 0) != 0 || c.K(2, 0) != 0 || c.K(2, 1) != 0 || c.K(2, 2) != 1.0) {
    return "camera_matrix must be [fx s cx; 0 fy cy; 0 0 1]";
  }
  const double cx = c.K(0, 2), cy = c.K(1, 2);
  if (cx < -margin * c.width || cx > (1 + margin) * c.width) {
    return "camera_matrix cx = " + num(cx) + ": the principal point must lie in the image (0.." +
           std::to_string(c.width) + ")";
  }
  if (cy < -margin * c.height || cy > (1 + margin) * c.height) {
    return "camera_matrix cy = " + num(cy) + ": the principal point must lie in the image (0.." +
           std::to_string(c.height) + ")";
  }
  size_t expected = 0;
  if (c.distortion_model == "plumb_bob") {
    expected = 5;
  } else if (c.distortion_model == "rational_polynomial") {
    expected = 8;
  } else {
    return "distortion_model '" + c.distortion_model +
           "' is not supported: use plumb_bob (5 coefficients) or rational_polynomial (8)";
  }
  if (c.D.size() != expected) {
    return "distortion_coefficients: " + c.distortion_model + " takes " + std::to_string(expected) + ", got " +
           std::to_string(c.D.size());
  }
  for (size_t i = 0; i < c.D.size(); ++i) {
    if (!std::isfinite(c.D[i])) return "distortion_coefficients[" + std::to_string(i) + "] is not finite";
  }
  if (!c.R.allFinite()) return "rectification_matrix is not finite";
  if (!((c.R.transpose() * c.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6) ||
      !(c.R.determinant() > 0)) {
    return "rectification_matrix is not a rotation (identity for a monocular camera)";
  }
  if (!c.P.allFinite()) return "projection_matrix is not finite";
  if (!(c.P(0, 0) > 0) || !(c.P(1, 1) > 0))
    return "projection_matrix: P[0][0] and P[1][1] must be > 0 (P = [K | 0] for a monocular camera)";
  if (const std::string problem = c.validate(); !problem.empty()) return problem;
  return "";
}

void write_camera_info_file(const std::string& path, const CameraCalibration& calib) {
  if (const std::string problem = calib.validate(); !problem.empty()) {
    throw std::runtime_error("refusing to write camera_info '" + path + "': " + problem);
  }
  io::write_file_atomically(path, camera_info_to_yaml(calib));
}

}  // namespace mcl::camera
