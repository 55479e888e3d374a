#include "multicam_localization/calib/hand_eye.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>
#include <stdexcept>

namespace mcl::calib {

HandEyeMethod hand_eye_method_from_name(const std::string& name) {
  if (name == "tsai") return HandEyeMethod::kTsai;
  if (name == "park") return HandEyeMethod::kPark;
  if (name == "horaud") return HandEyeMethod::kHoraud;
  if (name == "andreff") return HandEyeMethod::kAndreff;
  if (name == "daniilidis") return HandEyeMethod::kDaniilidis;
  throw std::invalid_argument("unknown hand-eye method '" + name + "': use tsai, park, horaud, andreff or daniilidis");
}

namespace {

// The stations as cv::calibrateHandEye takes them: rotations and translations apart.
struct OpenCvStations {
  std::vector<cv::Mat> R_base_gripper, t_base_gripper, R_camera_target, t_camera_target;
};

OpenCvStations opencv_stations(const std::vector<geometry::Transform>& T_base_gripper,
                               const std::vector<geometry::Transform>& T_camera_target) {
  OpenCvStations s;
  for (size_t i = 0; i < T_base_gripper.size(); ++i) {
    if (!T_base_gripper[i].matrix().allFinite() || !T_camera_target[i].matrix().allFinite()) {
      throw std::invalid_argument("hand-eye: station " + std::to_string(i) + " has a non-finite pose");
    }
    cv::Mat m;
    cv::eigen2cv(Eigen::Matrix3d(T_base_gripper[i].linear()), m);
    s.R_base_gripper.push_back(m.clone());
    cv::eigen2cv(Eigen::Vector3d(T_base_gripper[i].translation()), m);
    s.t_base_gripper.push_back(m.clone());
    cv::eigen2cv(Eigen::Matrix3d(T_camera_target[i].linear()), m);
    s.R_camera_target.push_back(m.clone());
    cv::eigen2cv(Eigen::Vector3d(T_camera_target[i].translation()), m);
    s.t_camera_target.push_back(m.clone());
  }
  return s;
}

// Rotation axes of the gripper motions must not all be parallel, or X is not determined.
void check_rotation_axes_spread(const std::vector<geometry::Transform>& T_base_gripper) {
  const size_t n = T_base_gripper.size();
  bool spread = false;
  Eigen::Vector3d first_axis = Eigen::Vector3d::Zero();
  for (size_t i = 0; i + 1 < n && !spread; ++i) {
    Eigen::AngleAxisd aa(Eigen::Matrix3d((T_base_gripper[i].inverse() * T_base_gripper[i + 1]).linear()));
    if (aa.angle() < 1e-3) continue;
    if (first_axis.isZero()) {
      first_axis = aa.axis();
    } else if (first_axis.cross(aa.axis()).norm() > 1e-2) {
      spread = true;
    }
  }
  if (!spread) {
    throw std::invalid_argument(
        "hand-eye: the gripper motions rotate about parallel axes (degenerate): rotate about"
        " at least two different axes");
  }
}

geometry::Transform solve_opencv_hand_eye(const OpenCvStations& s, HandEyeMethod method) {
  cv::Mat R, t;
  try {
    cv::calibrateHandEye(s.R_base_gripper, s.t_base_gripper, s.R_camera_target, s.t_camera_target, R, t,
                         static_cast<cv::HandEyeCalibrationMethod>(method));
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("hand-eye failed in OpenCV: ") + e.what());
  }
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  if (!Re.allFinite() || !te.allFinite()) throw std::runtime_error("hand-eye returned a non-finite result");
  return geometry::make_transform(geometry::nearest_rotation(Re), te);
}

// A = G_i^-1 G_j (gripper motion), B = C_i C_j^-1 (camera motion): A X = X B.
void set_consistency_rms(const std::vector<geometry::Transform>& T_base_gripper,
                         const std::vector<geometry::Transform>& T_camera_target, HandEyeResult& result) {
  const size_t n = T_base_gripper.size();
  double sr = 0, st = 0;
  int pairs = 0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const geometry::Transform A = T_base_gripper[i].inverse() * T_base_gripper[j];
      const geometry::Transform B = T_camera_target[i] * T_camera_target[j].inverse();
      const geometry::Transform L = A * result.T_gripper_camera, Rr = result.T_gripper_camera * B;
      const double ang = geometry::rotation_angle_between(L.linear(), Rr.linear());
      sr += ang * ang;
      st += (L.translation() - Rr.translation()).squaredNorm();
      ++pairs;
    }
  }
  result.rms_rotation_rad = std::sqrt(sr / pairs);
  result.rms_translation_m = std::sqrt(st / pairs);
}

}  // namespace

HandEyeResult calibrate_hand_eye(const std::vector<geometry::Transform>& T_base_gripper,
                                 const std::vector<geometry::Transform>& T_camera_target, HandEyeMethod method) {
  if (T_base_gripper.size() != T_camera_target.size()) {
    throw std::invalid_argument("hand-eye: " + std::to_string(T_base_gripper.size()) + " gripper poses but " +
                                std::to_string(T_camera_target.size()) + " target poses");
  }
  const size_t n = T_base_gripper.size();
  if (n < 3) {
    throw std::invalid_argument("hand-eye needs at least 3 stations (2 motions), got " + std::to_string(n));
  }
  const OpenCvStations stations = opencv_stations(T_base_gripper, T_camera_target);
  check_rotation_axes_spread(T_base_gripper);
  HandEyeResult result;
  result.T_gripper_camera = solve_opencv_hand_eye(stations, method);
  set_consistency_rms(T_base_gripper, T_camera_target, result);
  return result;
}

}  // namespace mcl::calib
