#include "multicam_localization/calib/bundle_adjustment.hpp"

#include "intrinsic_block.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <stdexcept>

namespace mcl::calib {

namespace {

constexpr int kIntrinsics = detail::kIntrinsicBlockSize;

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
    T pixel[2];
    detail::project_normalized(intr, p[0] / p[2], p[1] / p[2], pixel);
    r[0] = (pixel[0] - T(px_.x())) * T(inv_sigma_);
    r[1] = (pixel[1] - T(px_.y())) * T(inv_sigma_);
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

// Observations per camera and per point (distinct cameras); throws when an observation is out of
// range or invalid, a free point is seen by fewer than two cameras, no fixed point is observed, or a
// camera has fewer than 4 observations.
struct ObservationCounts {
  std::vector<int> per_camera, per_point;
};

ObservationCounts checked_counts(const std::vector<BaCamera>& cameras, const std::vector<BaPoint>& points,
                                 const std::vector<BaObservation>& observations) {
  const int nc = static_cast<int>(cameras.size()), np = static_cast<int>(points.size());
  ObservationCounts counts{std::vector<int>(nc, 0), std::vector<int>(np, 0)};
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
    ++counts.per_camera[o.camera];
    if (!seen[o.point][o.camera]) ++counts.per_point[o.point];
    seen[o.point][o.camera] = true;
  }
  bool any_fixed = false;
  for (int j = 0; j < np; ++j) {
    if (points[j].fixed && counts.per_point[j] > 0) any_fixed = true;
    if (!points[j].fixed && counts.per_point[j] < 2) {
      throw std::invalid_argument("joint refinement: free point " + std::to_string(j) + " is seen by " +
                                  std::to_string(counts.per_point[j]) + " camera(s); a shared target needs at least 2");
    }
  }
  if (!any_fixed) {
    throw std::invalid_argument(
        "joint refinement: no observed fixed reference point, so the map frame is free: keep"
        " the surveyed reference points fixed");
  }
  for (int i = 0; i < nc; ++i) {
    if (counts.per_camera[i] < 4) {
      throw std::invalid_argument("joint refinement: camera '" + cameras[i].name + "' has " +
                                  std::to_string(counts.per_camera[i]) + " observations; it needs at least 4");
    }
  }
  return counts;
}

// The problem's parameters: one pose and one intrinsic block per camera, the points.
struct BaBlocks {
  std::vector<std::array<double, 6>> poses;
  std::vector<std::array<double, kIntrinsics>> intrinsics;
  std::vector<Eigen::Vector3d> points;

  // Unweighted RMS reprojection error per camera.
  std::vector<double> rms_per_camera(const std::vector<BaObservation>& observations,
                                     const std::vector<int>& per_camera) const {
    std::vector<double> sq(poses.size(), 0.0);
    for (const auto& o : observations) {
      double r[2];
      ReprojectionResidual(o.pixel)(poses[o.camera].data(), intrinsics[o.camera].data(), points[o.point].data(), r);
      sq[o.camera] += r[0] * r[0] + r[1] * r[1];
    }
    std::vector<double> out(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) out[i] = std::sqrt(sq[i] / per_camera[i]);
    return out;
  }
};

BaBlocks initial_blocks(const std::vector<BaCamera>& cameras, const std::vector<BaPoint>& points) {
  BaBlocks b;
  for (const auto& camera : cameras) {
    if (camera.calibration.distortion_model == "equidistant") {
      throw std::invalid_argument("joint refinement supports pinhole cameras only (camera '" + camera.name + "')");
    }
    b.poses.push_back(pose_block(camera.T_camera_map));
    b.intrinsics.push_back(detail::intrinsic_block(camera.calibration));
  }
  for (const auto& point : points) b.points.push_back(point.position_map);
  return b;
}

}  // namespace

BaResult refine_jointly(const std::vector<BaCamera>& cameras, const std::vector<BaPoint>& points,
                        const std::vector<BaObservation>& observations, const BaOptions& options) {
  if (cameras.empty()) throw std::invalid_argument("joint refinement needs at least one camera");
  const ObservationCounts counts = checked_counts(cameras, points, observations);
  BaBlocks b = initial_blocks(cameras, points);

  ceres::Problem problem;
  for (const auto& o : observations) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6, kIntrinsics, 3>(
        new ReprojectionResidual(o.pixel, o.sigma_px));
    // The loss turns linear at huber_px pixels whatever the observation's sigma.
    ceres::LossFunction* loss = options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px / o.sigma_px) : nullptr;
    problem.AddResidualBlock(cost, loss, b.poses[o.camera].data(), b.intrinsics[o.camera].data(),
                             b.points[o.point].data());
  }
  for (size_t j = 0; j < points.size(); ++j) {
    if (counts.per_point[j] > 0 && points[j].fixed) problem.SetParameterBlockConstant(b.points[j].data());
  }
  for (auto& intrinsics : b.intrinsics) {
    if (!options.refine_intrinsics) {
      problem.SetParameterBlockConstant(intrinsics.data());
    } else {
      // fx fy cx cy k1 k2 free; tangential and higher-order terms held.
      problem.SetManifold(intrinsics.data(), new ceres::SubsetManifold(kIntrinsics, {6, 7, 8, 9, 10, 11}));
    }
  }

  BaResult result;
  result.camera_rms_before_px = b.rms_per_camera(observations, counts.per_camera);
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
  result.camera_rms_px = b.rms_per_camera(observations, counts.per_camera);
  double sq = 0;
  for (size_t i = 0; i < cameras.size(); ++i)
    sq += result.camera_rms_px[i] * result.camera_rms_px[i] * counts.per_camera[i];
  result.rms_px = std::sqrt(sq / observations.size());
  result.cameras = cameras;
  for (size_t i = 0; i < cameras.size(); ++i) {
    result.cameras[i].T_camera_map = pose_from_block(b.poses[i]);
    detail::set_from_intrinsic_block(b.intrinsics[i], result.cameras[i].calibration);
    if (options.refine_intrinsics) result.cameras[i].calibration.set_monocular_projection();
  }
  result.points_map = b.points;
  return result;
}

}  // namespace mcl::calib
