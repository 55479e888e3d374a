#include "multicam_localization/calib/bundle_adjustment.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <stdexcept>

namespace mcl::calib {

namespace {

// Intrinsics block: fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV order, rational model terms zero
// for plumb_bob).
constexpr int kIntrinsics = 12;

struct ReprojectionResidual {
  // Residuals in pixels divided by the observation's sigma (whitened).
  explicit ReprojectionResidual(const Eigen::Vector2d& px, double sigma_px = 1.0)
      : px_(px), inv_sigma_(1.0 / sigma_px) {}
  template <typename T>
  bool operator()(const T* pose, const T* intr, const T* point, T* r) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const T radial =
        (T(1) + intr[4] * r2 + intr[5] * r4 + intr[8] * r6) / (T(1) + intr[9] * r2 + intr[10] * r4 + intr[11] * r6);
    const T xd = x * radial + T(2) * intr[6] * x * y + intr[7] * (r2 + T(2) * x * x);
    const T yd = y * radial + intr[6] * (r2 + T(2) * y * y) + T(2) * intr[7] * x * y;
    r[0] = (intr[0] * xd + intr[2] - T(px_.x())) * T(inv_sigma_);
    r[1] = (intr[1] * yd + intr[3] - T(px_.y())) * T(inv_sigma_);
    return true;
  }
  Eigen::Vector2d px_;
  double inv_sigma_;
};

std::array<double, 6> pose_block(const geometry::Transform& T) {
  Eigen::AngleAxisd aa(T.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  return {r.x(), r.y(), r.z(), T.translation().x(), T.translation().y(), T.translation().z()};
}

geometry::Transform pose_from_block(const std::array<double, 6>& b) {
  const Eigen::Vector3d r(b[0], b[1], b[2]);
  const double a = r.norm();
  const Eigen::Matrix3d R = a < 1e-15 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(a, r / a).toRotationMatrix();
  return geometry::make_transform(R, Eigen::Vector3d(b[3], b[4], b[5]));
}

}  // namespace

BaResult refine_jointly(const std::vector<BaCamera>& cameras, const std::vector<BaPoint>& points,
                        const std::vector<BaObservation>& observations, const BaOptions& options) {
  const int nc = static_cast<int>(cameras.size()), np = static_cast<int>(points.size());
  if (nc == 0) throw std::invalid_argument("joint refinement needs at least one camera");
  std::vector<int> per_camera(nc, 0), per_point(np, 0);
  std::vector<std::vector<bool>> seen(np, std::vector<bool>(nc, false));
  for (const auto& o : observations) {
    if (o.camera < 0 || o.camera >= nc || o.point < 0 || o.point >= np) {
      throw std::invalid_argument("joint refinement: observation refers to camera " + std::to_string(o.camera) +
                                  " / point " + std::to_string(o.point) + ", out of range");
    }
    if (!o.pixel.allFinite()) throw std::invalid_argument("joint refinement: non-finite pixel");
    if (!(o.sigma_px > 0.0) || !std::isfinite(o.sigma_px)) {
      throw std::invalid_argument("joint refinement: observation sigma_px must be positive and finite");
    }
    ++per_camera[o.camera];
    if (!seen[o.point][o.camera]) ++per_point[o.point];
    seen[o.point][o.camera] = true;
  }
  bool any_fixed = false;
  for (int j = 0; j < np; ++j) {
    if (points[j].fixed && per_point[j] > 0) any_fixed = true;
    if (!points[j].fixed && per_point[j] < 2) {
      throw std::invalid_argument("joint refinement: free point " + std::to_string(j) + " is seen by " +
                                  std::to_string(per_point[j]) + " camera(s); a shared target needs at least 2");
    }
  }
  if (!any_fixed) {
    throw std::invalid_argument(
        "joint refinement: no observed fixed reference point, so the map frame is free: keep"
        " the surveyed reference points fixed");
  }
  for (int i = 0; i < nc; ++i) {
    if (per_camera[i] < 4) {
      throw std::invalid_argument("joint refinement: camera '" + cameras[i].name + "' has " +
                                  std::to_string(per_camera[i]) + " observations; it needs at least 4");
    }
  }

  std::vector<std::array<double, 6>> poses(nc);
  std::vector<std::array<double, kIntrinsics>> intr(nc);
  for (int i = 0; i < nc; ++i) {
    const auto& c = cameras[i].calibration;
    if (c.distortion_model == "equidistant") {
      throw std::invalid_argument("joint refinement supports pinhole cameras only (camera '" + cameras[i].name + "')");
    }
    poses[i] = pose_block(cameras[i].T_camera_map);
    intr[i].fill(0.0);
    intr[i][0] = c.K(0, 0);
    intr[i][1] = c.K(1, 1);
    intr[i][2] = c.K(0, 2);
    intr[i][3] = c.K(1, 2);
    // D is k1 k2 p1 p2 [k3 [k4 k5 k6]]: same order as the block from index 4.
    for (size_t k = 0; k < c.D.size() && k < 8; ++k) intr[i][4 + k] = c.D[k];
  }
  std::vector<Eigen::Vector3d> pts(np);
  for (int j = 0; j < np; ++j) pts[j] = points[j].position_map;

  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> blocks;
  for (const auto& o : observations) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6, kIntrinsics, 3>(
        new ReprojectionResidual(o.pixel, o.sigma_px));
    // The loss turns linear at huber_px pixels whatever the observation's sigma.
    ceres::LossFunction* loss = options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px / o.sigma_px) : nullptr;
    blocks.push_back(
        problem.AddResidualBlock(cost, loss, poses[o.camera].data(), intr[o.camera].data(), pts[o.point].data()));
  }
  for (int j = 0; j < np; ++j) {
    if (per_point[j] > 0 && points[j].fixed) problem.SetParameterBlockConstant(pts[j].data());
  }
  for (int i = 0; i < nc; ++i) {
    if (!options.refine_intrinsics) {
      problem.SetParameterBlockConstant(intr[i].data());
    } else {
      // fx fy cx cy k1 k2 free; tangential and higher-order terms held.
      problem.SetManifold(intr[i].data(), new ceres::SubsetManifold(kIntrinsics, {6, 7, 8, 9, 10, 11}));
    }
  }

  const auto rms_per_camera = [&]() {
    std::vector<double> sq(nc, 0.0);
    for (const auto& o : observations) {
      double r[2];
      ReprojectionResidual(o.pixel)(poses[o.camera].data(), intr[o.camera].data(), pts[o.point].data(), r);
      sq[o.camera] += r[0] * r[0] + r[1] * r[1];
    }
    std::vector<double> out(nc);
    for (int i = 0; i < nc; ++i) out[i] = std::sqrt(sq[i] / per_camera[i]);
    return out;
  };

  BaResult result;
  result.camera_rms_before_px = rms_per_camera();
  ceres::Solver::Options opt;
  opt.max_num_iterations = options.max_iterations;
  opt.linear_solver_type = ceres::DENSE_SCHUR;
  opt.function_tolerance = 1e-12;
  opt.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    throw std::runtime_error("joint refinement failed: " + summary.message);
  }
  result.iterations = static_cast<int>(summary.iterations.size());
  result.report = summary.BriefReport();
  result.camera_rms_px = rms_per_camera();
  double sq = 0;
  for (int i = 0; i < nc; ++i) sq += result.camera_rms_px[i] * result.camera_rms_px[i] * per_camera[i];
  result.rms_px = std::sqrt(sq / observations.size());
  result.cameras = cameras;
  for (int i = 0; i < nc; ++i) {
    result.cameras[i].T_camera_map = pose_from_block(poses[i]);
    auto& c = result.cameras[i].calibration;
    c.K(0, 0) = intr[i][0];
    c.K(1, 1) = intr[i][1];
    c.K(0, 2) = intr[i][2];
    c.K(1, 2) = intr[i][3];
    for (size_t k = 0; k < c.D.size() && k < 8; ++k) c.D[k] = intr[i][4 + k];
    if (options.refine_intrinsics) c.set_monocular_projection();
  }
  result.points_map = pts;
  return result;
}

}  // namespace mcl::calib
