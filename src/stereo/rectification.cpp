#include "multicam_localization/stereo/rectification.hpp"

#include <yaml-cpp/yaml.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace mcl::stereo {
namespace {

cv::Mat to_cv(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

std::string dir_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

camera::CameraCalibration load_view(const YAML::Node& root, const std::string& key, const std::string& base_dir) {
  const YAML::Node node = root[key];
  if (!node)
    throw std::runtime_error("stereo calibration: missing key '" + key + "' (a camera_info file path or its content)");
  try {
    if (node.IsScalar()) {
      std::string path = node.as<std::string>();
      if (!path.empty() && path[0] != '/') path = base_dir + "/" + path;
      return camera::read_camera_info_file(path);
    }
    if (node.IsMap()) {
      YAML::Emitter emitter;
      emitter << node;
      return camera::parse_camera_info_yaml(emitter.c_str());
    }
  } catch (const std::exception& e) {
    throw std::runtime_error("stereo calibration '" + key + "': " + e.what());
  }
  throw std::runtime_error("stereo calibration: '" + key +
                           "' must be a camera_info file path or a camera_info mapping");
}

}  // namespace

double RectifiedGeometry::depth_m(double disparity_px) const {
  const double d = disparity_px - disparity_offset_px();
  if (!(d > 0)) return std::numeric_limits<double>::infinity();
  return fx * baseline_m / d;
}

double RectifiedGeometry::disparity_px(double depth) const {
  if (!(depth > 0)) throw std::invalid_argument("disparity_px: depth must be positive");
  return fx * baseline_m / depth + disparity_offset_px();
}

RectifiedGeometry rectified_geometry(const StereoCalibration& calib) {
  const auto& Pl = calib.left.P;
  const auto& Pr = calib.right.P;
  if (calib.left.width != calib.right.width || calib.left.height != calib.right.height) {
    throw std::invalid_argument("stereo calibration: left and right image sizes differ (" +
                                std::to_string(calib.left.width) + "x" + std::to_string(calib.left.height) + " vs " +
                                std::to_string(calib.right.width) + "x" + std::to_string(calib.right.height) + ")");
  }
  for (const auto* view : {&calib.left, &calib.right}) {
    const std::string why = view->validate();
    if (!why.empty()) throw std::invalid_argument("stereo calibration (" + view->camera_name + "): " + why);
  }
  if (!(Pl(0, 0) > 0) || !(Pl(1, 1) > 0)) {
    throw std::invalid_argument(
        "stereo calibration: the left projection_matrix is empty; run a stereo calibration "
        "(camera_calibration or cv::stereoRectify) so that P holds the rectified camera");
  }
  const double tol = 1e-6 * Pl(0, 0);
  if (std::abs(Pl(0, 0) - Pr(0, 0)) > tol || std::abs(Pl(1, 1) - Pr(1, 1)) > tol ||
      std::abs(Pl(1, 2) - Pr(1, 2)) > tol) {
    throw std::invalid_argument(
        "stereo calibration: left and right projection matrices differ in fx, fy or cy; "
        "this is not a horizontally rectified pair (vertical rigs are not supported)");
  }
  if (std::abs(Pr(1, 3)) > tol * 1e3) {
    throw std::invalid_argument(
        "stereo calibration: P_right(1,3) is not zero: the pair is rectified vertically, "
        "which this matcher does not support");
  }
  RectifiedGeometry g;
  g.width = calib.left.width;
  g.height = calib.left.height;
  g.fx = Pl(0, 0);
  g.fy = Pl(1, 1);
  g.cx = Pl(0, 2);
  g.cy = Pl(1, 2);
  g.cx_right = Pr(0, 2);
  // P_right(0,3) = -fx * Tx with Tx the right camera's x position in the left rectified frame.
  g.baseline_m = -(Pr(0, 3) - Pl(0, 3)) / Pr(0, 0);
  if (!(g.baseline_m > 0)) {
    throw std::invalid_argument(
        "stereo calibration: P_right(0,3) must be -fx * baseline < 0 (right camera to the right "
        "of the left one); got baseline " +
        std::to_string(g.baseline_m) + " m. Are left and right swapped?");
  }
  return g;
}

StereoCalibration parse_stereo_calibration_yaml(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("stereo calibration YAML does not parse: ") + e.what());
  }
  if (!root.IsMap()) throw std::runtime_error("stereo calibration YAML: expected a mapping with 'left' and 'right'");
  StereoCalibration calib{load_view(root, "left", base_dir), load_view(root, "right", base_dir)};
  (void)rectified_geometry(calib);  // fail early with the reason
  return calib;
}

StereoCalibration read_stereo_calibration_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read stereo calibration file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return parse_stereo_calibration_yaml(ss.str(), dir_of(path));
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

StereoCalibration rectified_pair_calibration(int width, int height, double f_px, double cx, double cy,
                                             double baseline_m, double cx_right) {
  StereoCalibration calib;
  for (auto* view : {&calib.left, &calib.right}) {
    view->width = width;
    view->height = height;
    view->K << f_px, 0, (view == &calib.left ? cx : cx_right), 0, f_px, cy, 0, 0, 1;
    view->D.assign(5, 0.0);
    view->R.setIdentity();
    view->set_monocular_projection();
  }
  calib.left.camera_name = "left";
  calib.right.camera_name = "right";
  calib.right.P(0, 3) = -f_px * baseline_m;
  return calib;
}

StereoCalibration scale_calibration(const StereoCalibration& calib, double scale) {
  if (!(scale > 0)) throw std::invalid_argument("scale_calibration: scale must be positive");
  StereoCalibration out = calib;
  for (auto* v : {&out.left, &out.right}) {
    v->width = static_cast<int>(std::lround(v->width * scale));
    v->height = static_cast<int>(std::lround(v->height * scale));
    // Pixel centres: u' + 0.5 = s (u + 0.5).
    v->K.row(0) *= scale;
    v->K.row(1) *= scale;
    v->K(0, 2) += 0.5 * scale - 0.5;
    v->K(1, 2) += 0.5 * scale - 0.5;
    v->P.row(0) *= scale;
    v->P.row(1) *= scale;
    v->P(0, 2) += 0.5 * scale - 0.5;
    v->P(1, 2) += 0.5 * scale - 0.5;
  }
  return out;
}

Rectifier::Rectifier(const StereoCalibration& calib) : calib_(calib), geometry_(rectified_geometry(calib)) {
  const cv::Size size(geometry_.width, geometry_.height);
  auto is_plain = [](const camera::CameraCalibration& c) {
    bool no_distortion = true;
    for (double d : c.D) no_distortion = no_distortion && d == 0.0;
    return no_distortion && c.R.isIdentity(1e-12) && c.P.leftCols<3>().isApprox(c.K, 1e-12);
  };
  identity_ = is_plain(calib.left) && is_plain(calib.right);
  if (identity_) return;
  auto make_maps = [&](const camera::CameraCalibration& c, cv::Mat& map1, cv::Mat& map2) {
    const cv::Mat P = to_cv(c.P);
    cv::initUndistortRectifyMap(to_cv(c.K), cv::Mat(c.D), to_cv(c.R), P.colRange(0, 3), size, CV_16SC2, map1, map2);
  };
  make_maps(calib.left, left_map1_, left_map2_);
  make_maps(calib.right, right_map1_, right_map2_);
}

void Rectifier::rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left_rect, cv::Mat& right_rect) {
  const cv::Size size(geometry_.width, geometry_.height);
  if (left_raw.size() != size || right_raw.size() != size) {
    std::ostringstream why;
    why << "rectify: images are " << left_raw.cols << "x" << left_raw.rows << " and " << right_raw.cols << "x"
        << right_raw.rows << " but the calibration is for " << size.width << "x" << size.height;
    throw std::invalid_argument(why.str());
  }
  auto grey = [](const cv::Mat& in, cv::Mat& buffer) -> const cv::Mat& {
    if (in.depth() != CV_8U) throw std::invalid_argument("rectify: images must be 8-bit (mono8, bgr8, rgb8, bgra8)");
    if (in.channels() == 1) return in;
    cv::cvtColor(in, buffer, in.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    return buffer;
  };
  const cv::Mat& lg = grey(left_raw, left_grey_);
  const cv::Mat& rg = grey(right_raw, right_grey_);
  if (identity_) {
    lg.copyTo(left_rect);
    rg.copyTo(right_rect);
    return;
  }
  cv::remap(lg, left_rect, left_map1_, left_map2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(rg, right_rect, right_map1_, right_map2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

}  // namespace mcl::stereo
