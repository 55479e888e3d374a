#include "multicam_localization/calib/rig_solver.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <set>
#include <stdexcept>

namespace mcl::calib {
namespace {

using geometry::Transform;
constexpr int kIntrinsics = 12;  // fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's order)

cv::Matx33d cv_K(const camera::CameraCalibration& c) {
  cv::Matx33d K;
  cv::eigen2cv(c.K, K);
  return K;
}

std::vector<cv::Point3f> view_object_points(const TargetView& v, const std::vector<cv::Point3f>& all) {
  std::vector<cv::Point3f> out;
  out.reserve(v.ids.size());
  for (int id : v.ids) out.push_back(all.at(id));
  return out;
}

Transform from_rt(const cv::Vec3d& r, const cv::Vec3d& t) {
  cv::Matx33d R;
  cv::Rodrigues(r, R);
  Eigen::Matrix3d Re;
  cv::cv2eigen(R, Re);
  Transform T = Transform::Identity();
  T.linear() = Re;
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return T;
}

// Six parameters: rotation vector, translation.
std::array<double, 6> to_params(const Transform& T) {
  std::array<double, 6> p{};
  const Eigen::AngleAxisd aa(T.linear());
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  for (int i = 0; i < 3; ++i) p[i] = r[i], p[3 + i] = T.translation()[i];
  return p;
}
Transform from_params(const double* p) {
  const Eigen::Vector3d r(p[0], p[1], p[2]);
  Transform T = Transform::Identity();
  if (r.norm() > 0) T.linear() = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return T;
}

double rotation_angle_deg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI; }

// Board point -> pixel through T_ref_board, T_ref_camera and the camera's intrinsics.
struct Reprojection {
  Reprojection(const cv::Point3f& object, const cv::Point2f& pixel)
      : X(object.x), Y(object.y), Z(object.z), u(pixel.x), v(pixel.y) {}
  template <typename T>
  bool operator()(const T* cam, const T* board, const T* k, T* residual) const {
    const T obj[3] = {T(X), T(Y), T(Z)};
    T p_ref[3];
    ceres::AngleAxisRotatePoint(board, obj, p_ref);
    for (int i = 0; i < 3; ++i) p_ref[i] += board[3 + i];
    const T d[3] = {p_ref[0] - cam[3], p_ref[1] - cam[4], p_ref[2] - cam[5]};
    const T inverse[3] = {-cam[0], -cam[1], -cam[2]};
    T p[3];
    ceres::AngleAxisRotatePoint(inverse, d, p);
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const T radial = (T(1) + k[4] * r2 + k[5] * r4 + k[8] * r6) / (T(1) + k[9] * r2 + k[10] * r4 + k[11] * r6);
    const T xd = x * radial + T(2) * k[6] * x * y + k[7] * (r2 + T(2) * x * x);
    const T yd = y * radial + k[6] * (r2 + T(2) * y * y) + T(2) * k[7] * x * y;
    residual[0] = k[0] * xd + k[2] - T(u);
    residual[1] = k[1] * yd + k[3] - T(v);
    return true;
  }
  double X, Y, Z, u, v;
};

std::array<double, kIntrinsics> to_intrinsics(const camera::CameraCalibration& c) {
  std::array<double, kIntrinsics> k{};
  k[0] = c.K(0, 0), k[1] = c.K(1, 1), k[2] = c.K(0, 2), k[3] = c.K(1, 2);
  for (size_t i = 0; i < c.D.size() && i < 8; ++i) k[4 + i] = c.D[i];
  return k;
}
void from_intrinsics(const std::array<double, kIntrinsics>& k, camera::CameraCalibration& c) {
  c.K(0, 0) = k[0], c.K(1, 1) = k[1], c.K(0, 2) = k[2], c.K(1, 2) = k[3];
  for (size_t i = 0; i < c.D.size() && i < 8; ++i) c.D[i] = k[4 + i];
  c.set_monocular_projection();
}

struct WorkView {
  int camera, instant;
  TargetView view;                             // ids as used (turned for a chessboard when needed)
  std::optional<Transform> T_camera_board[2];  // as detected, and turned by 180 degrees
  bool rejected = false;
};

TargetView turned(const TargetView& v, const TargetSpec& target) {
  const auto map = target.rotated_ids();
  std::vector<std::pair<int, cv::Point2f>> p;
  for (size_t i = 0; i < v.ids.size(); ++i) p.emplace_back(map[v.ids[i]], v.pixels[i]);
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  TargetView out;
  for (const auto& [id, px] : p) out.ids.push_back(id), out.pixels.push_back(px);
  return out;
}

double view_rms(const TargetView& v, const std::vector<cv::Point3f>& object, const camera::CameraCalibration& c,
                const Transform& T_camera_board) {
  std::vector<cv::Point2f> proj;
  const Eigen::AngleAxisd aa(T_camera_board.linear());
  const Eigen::Vector3d r = aa.angle() * aa.axis(), t = T_camera_board.translation();
  cv::projectPoints(view_object_points(v, object), cv::Vec3d(r.x(), r.y(), r.z()), cv::Vec3d(t.x(), t.y(), t.z()),
                    cv_K(c), c.D, proj);
  double s = 0;
  for (size_t i = 0; i < proj.size(); ++i) s += std::pow(cv::norm(proj[i] - v.pixels[i]), 2);
  return std::sqrt(s / std::max<size_t>(1, proj.size()));
}

// The relative pose most candidates agree with (within 2 degrees and 2 cm + 2 %), averaged over
// those that agree.
std::optional<Transform> consensus(const std::vector<Transform>& candidates, int* support_out) {
  int best = -1, best_support = 0;
  auto agrees = [](const Transform& a, const Transform& b) {
    const double tol = 0.02 + 0.02 * a.translation().norm();
    return rotation_angle_deg(a.linear().transpose() * b.linear()) < 2.0 &&
           (a.translation() - b.translation()).norm() < tol;
  };
  for (size_t i = 0; i < candidates.size(); ++i) {
    int s = 0;
    for (const auto& c : candidates) s += agrees(candidates[i], c);
    if (s > best_support) best_support = s, best = static_cast<int>(i);
  }
  if (best < 0) return std::nullopt;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond q0(candidates[best].linear());
  for (const auto& c : candidates) {
    if (!agrees(candidates[best], c)) continue;
    Eigen::Quaterniond qc(c.linear());
    if (qc.dot(q0) < 0) qc.coeffs() *= -1;
    q += qc.coeffs();
    t += c.translation();
  }
  Transform T = Transform::Identity();
  T.linear() = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
  T.translation() = t / best_support;
  if (support_out) *support_out = best_support;
  return T;
}

}  // namespace

std::optional<Transform> board_pose(const TargetView& view, const TargetSpec& target,
                                    const camera::CameraCalibration& c) {
  if (view.ids.size() < 4) return std::nullopt;
  const auto object = view_object_points(view, target.object_points());
  cv::Vec3d r, t;
  try {
    if (!cv::solvePnP(object, view.pixels, cv_K(c), c.D, r, t, false, cv::SOLVEPNP_IPPE)) return std::nullopt;
    cv::solvePnPRefineLM(object, view.pixels, cv_K(c), c.D, r, t);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  if (!std::isfinite(t[2]) || t[2] <= 0) return std::nullopt;
  return from_rt(r, t);
}

RigSolution solve_rig(const std::vector<RigCameraInput>& cameras, const std::vector<RigView>& input_views,
                      const TargetSpec& target, const RigSolveOptions& options) {
  const int n = static_cast<int>(cameras.size());
  if (n < 2) throw std::invalid_argument("rig calibration needs at least two cameras");
  const auto object = target.object_points();
  RigSolution sol;
  sol.cameras.resize(n);
  for (int c = 0; c < n; ++c) sol.cameras[c].name = cameras[c].name;

  std::vector<WorkView> views;
  for (const auto& v : input_views) {
    if (v.camera < 0 || v.camera >= n)
      throw std::invalid_argument("a view names camera index " + std::to_string(v.camera));
    for (int id : v.view.ids)
      if (id < 0 || id >= target.corner_count())
        throw std::invalid_argument("a view has corner id " + std::to_string(id) + " outside the target");
    if (static_cast<int>(v.view.ids.size()) < options.min_corners) continue;
    views.push_back({v.camera, v.instant, v.view, {}, false});
  }
  auto fail = [&](int c, const std::string& why) {
    sol.cameras[c].solved = false;
    sol.cameras[c].error = why;
    sol.errors.push_back("camera '" + cameras[c].name + "': " + why);
  };
  std::vector<bool> usable(n, true);

  // 1. Intrinsics per camera.
  for (int c = 0; c < n; ++c) {
    auto& res = sol.cameras[c];
    std::vector<int> mine;
    for (size_t i = 0; i < views.size(); ++i)
      if (views[i].camera == c) mine.push_back(static_cast<int>(i));
    if (cameras[c].intrinsics) {
      res.calibration = *cameras[c].intrinsics;
      const auto& model = res.calibration.distortion_model;
      if (model != "plumb_bob" && model != "rational_polynomial" && !(model == "none" || model.empty())) {
        fail(c, "its camera_info uses distortion model '" + model +
                    "'; rig calibration supports plumb_bob and rational_polynomial");
        usable[c] = false;
        continue;
      }
    } else {
      if (mine.size() < 4) {
        fail(c, "only " + std::to_string(mine.size()) +
                    " board views (at least 4 are needed to estimate its intrinsics; give --intrinsics or wave the "
                    "board in its view)");
        usable[c] = false;
        continue;
      }
      std::vector<std::vector<cv::Point3f>> obj;
      std::vector<std::vector<cv::Point2f>> img;
      const int take = std::min<int>(options.max_intrinsic_views, static_cast<int>(mine.size()));
      for (int k = 0; k < take; ++k) {
        const auto& v = views[mine[static_cast<size_t>(k) * mine.size() / take]].view;
        obj.push_back(view_object_points(v, object));
        img.push_back(v.pixels);
      }
      cv::Mat K, D;
      std::vector<cv::Mat> rv, tv;
      try {
        res.intrinsic_rms_px = cv::calibrateCamera(obj, img, cameras[c].image_size, K, D, rv, tv, cv::CALIB_FIX_K3);
      } catch (const cv::Exception& e) {
        fail(c, std::string("intrinsic calibration failed: ") + e.what());
        usable[c] = false;
        continue;
      }
      res.intrinsics_estimated = true;
      auto& cal = res.calibration;
      cal.camera_name = cameras[c].name;
      cal.width = cameras[c].image_size.width;
      cal.height = cameras[c].image_size.height;
      cv::cv2eigen(cv::Matx33d(K), cal.K);
      cal.distortion_model = "plumb_bob";
      cal.D.assign(D.ptr<double>(), D.ptr<double>() + 5);
      cal.set_monocular_projection();
    }
    if (res.calibration.camera_name.empty()) res.calibration.camera_name = cameras[c].name;
  }

  // 2. Board pose of every view (both orientations for a chessboard).
  for (auto& v : views) {
    if (!usable[v.camera]) continue;
    const auto& cal = sol.cameras[v.camera].calibration;
    v.T_camera_board[0] = board_pose(v.view, target, cal);
    if (target.ambiguous_orientation()) v.T_camera_board[1] = board_pose(turned(v.view, target), target, cal);
  }
  views.erase(std::remove_if(views.begin(), views.end(),
                             [&](const WorkView& v) { return !usable[v.camera] || !v.T_camera_board[0]; }),
              views.end());

  // 3. Camera graph: shared instants per pair.
  std::map<int, std::vector<int>> by_instant;  // instant -> view indices
  for (size_t i = 0; i < views.size(); ++i) by_instant[views[i].instant].push_back(static_cast<int>(i));
  std::vector<std::vector<int>> shared(n, std::vector<int>(n, 0));
  for (const auto& [instant, vs] : by_instant)
    for (int a : vs)
      for (int b : vs)
        if (views[a].camera != views[b].camera) shared[views[a].camera][views[b].camera]++;
  // Components; the reference is the first listed camera of the largest.
  std::vector<int> component(n, -1);
  int components = 0;
  for (int c = 0; c < n; ++c) {
    if (component[c] >= 0 || !usable[c]) continue;
    std::vector<int> stack = {c};
    component[c] = components;
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      for (int b = 0; b < n; ++b)
        if (shared[a][b] > 0 && component[b] < 0) component[b] = components, stack.push_back(b);
    }
    ++components;
  }
  std::vector<int> size(components, 0);
  for (int c = 0; c < n; ++c)
    if (component[c] >= 0) size[component[c]]++;
  int ref = -1;
  for (int c = 0; c < n; ++c)
    if (component[c] >= 0 && (ref < 0 || size[component[c]] > size[component[ref]])) ref = c;
  if (ref < 0 || size[component[ref]] < 2) {
    for (int c = 0; c < n; ++c)
      if (usable[c])
        fail(c, "shares no board instant with any other camera (wave the board where two cameras see it at once)");
    throw std::invalid_argument("no two cameras saw the board at the same instant: " +
                                (sol.errors.empty() ? std::string("no usable views") : sol.errors.front()));
  }
  sol.reference = ref;
  for (int c = 0; c < n; ++c)
    if (usable[c] && component[c] != component[ref]) {
      fail(c, "shares no board instant with '" + cameras[ref].name +
                  "' or any camera linked to it (wave the board where this camera and one of those see it at once)");
      usable[c] = false;
    }

  // 4. Strongest spanning tree from the reference (Prim, most shared instants first); each edge's
  // relative pose is the consensus of its instants.
  std::vector<std::optional<Transform>> T_ref_camera(n);
  T_ref_camera[ref] = Transform::Identity();
  std::vector<int> order = {ref};
  while (true) {
    int best_a = -1, best_b = -1;
    for (int a : order)
      for (int b = 0; b < n; ++b)
        if (usable[b] && !T_ref_camera[b] && shared[a][b] > 0 && (best_a < 0 || shared[a][b] > shared[best_a][best_b]))
          best_a = a, best_b = b;
    if (best_a < 0) break;
    std::vector<Transform> candidates;  // T_a_b
    for (const auto& [instant, vs] : by_instant)
      for (int va : vs)
        for (int vb : vs)
          if (views[va].camera == best_a && views[vb].camera == best_b)
            for (const auto& Tb : views[vb].T_camera_board)
              if (Tb) candidates.push_back(*views[va].T_camera_board[0] * Tb->inverse());
    const auto T_a_b = consensus(candidates, nullptr);
    T_ref_camera[best_b] = *T_ref_camera[best_a] * *T_a_b;
    order.push_back(best_b);
  }

  // 5. Board pose per instant from the view with most corners; every other view of the instant in
  // the orientation that fits it (a chessboard's corner order may be turned).
  std::map<int, std::array<double, 6>> board_params;
  for (auto& [instant, vs] : by_instant) {
    int anchor = -1;
    for (int v : vs)
      if (usable[views[v].camera] && (anchor < 0 || views[v].view.ids.size() > views[anchor].view.ids.size()))
        anchor = v;
    int usable_views = 0;
    for (int v : vs) usable_views += usable[views[v].camera];
    if (anchor < 0 || usable_views < 1) continue;
    const Transform T_ref_board = *T_ref_camera[views[anchor].camera] * *views[anchor].T_camera_board[0];
    board_params[instant] = to_params(T_ref_board);
    for (int v : vs) {
      auto& w = views[v];
      if (!usable[w.camera] || v == anchor || !target.ambiguous_orientation()) continue;
      const auto& cal = sol.cameras[w.camera].calibration;
      const Transform T_camera_board = T_ref_camera[w.camera]->inverse() * T_ref_board;
      const TargetView other = turned(w.view, target);
      if (view_rms(other, object, cal, T_camera_board) < view_rms(w.view, object, cal, T_camera_board)) w.view = other;
    }
  }

  // 6. Bundle adjustment with outlier view removal.
  std::vector<std::array<double, 6>> cam_params(n);
  std::vector<std::array<double, kIntrinsics>> intr(n);
  for (int c = 0; c < n; ++c)
    if (usable[c]) cam_params[c] = to_params(*T_ref_camera[c]), intr[c] = to_intrinsics(sol.cameras[c].calibration);
  ceres::Solver::Summary summary;
  auto view_used = [&](const WorkView& w) { return usable[w.camera] && !w.rejected && board_params.count(w.instant); };
  std::vector<double> view_rms_px(views.size(), 0.0);
  for (int round = 0;; ++round) {
    ceres::Problem problem;
    for (auto& w : views) {
      if (!view_used(w)) continue;
      double* board = board_params[w.instant].data();
      for (size_t i = 0; i < w.view.ids.size(); ++i) {
        auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 6, 6, kIntrinsics>(
            new Reprojection(object[w.view.ids[i]], w.view.pixels[i]));
        problem.AddResidualBlock(cost, options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px) : nullptr,
                                 cam_params[w.camera].data(), board, intr[w.camera].data());
      }
    }
    for (int c = 0; c < n; ++c) {
      if (!usable[c] || !problem.HasParameterBlock(cam_params[c].data())) continue;
      if (c == ref) problem.SetParameterBlockConstant(cam_params[c].data());
      if (!options.refine_intrinsics) {
        problem.SetParameterBlockConstant(intr[c].data());
      } else {
        // Only the coefficients of the camera's model move.
        std::vector<int> fixed;
        const size_t nd = sol.cameras[c].calibration.D.size();
        for (int k = 4 + static_cast<int>(std::min<size_t>(nd, 8)); k < kIntrinsics; ++k) fixed.push_back(k);
        if (sol.cameras[c].calibration.distortion_model == "plumb_bob")
          fixed.push_back(8);  // k3 as estimated (fixed at 0)
        std::sort(fixed.begin(), fixed.end());
        fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
        if (!fixed.empty()) problem.SetManifold(intr[c].data(), new ceres::SubsetManifold(kIntrinsics, fixed));
      }
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.max_num_iterations = options.max_iterations;
    so.num_threads = 2;
    ceres::Solve(so, &problem, &summary);
    sol.iterations += static_cast<int>(summary.iterations.size());

    // Per-view RMS with the refined parameters.
    std::vector<double> used_rms;
    for (size_t k = 0; k < views.size(); ++k) {
      auto& w = views[k];
      if (!usable[w.camera] || !board_params.count(w.instant)) continue;
      camera::CameraCalibration cal = sol.cameras[w.camera].calibration;
      from_intrinsics(intr[w.camera], cal);
      const Transform T_camera_board =
          from_params(cam_params[w.camera].data()).inverse() * from_params(board_params[w.instant].data());
      view_rms_px[k] = view_rms(w.view, object, cal, T_camera_board);
      if (!w.rejected) used_rms.push_back(view_rms_px[k]);
    }
    if (round >= options.max_rejection_rounds || options.outlier_factor <= 0 || used_rms.empty()) break;
    std::nth_element(used_rms.begin(), used_rms.begin() + used_rms.size() / 2, used_rms.end());
    const double limit = std::max(options.outlier_factor * used_rms[used_rms.size() / 2], options.outlier_min_rms_px);
    bool changed = false;
    for (size_t k = 0; k < views.size(); ++k)
      if (view_used(views[k]) && view_rms_px[k] > limit) views[k].rejected = changed = true;
    if (!changed) break;
  }

  // 7. Results: per-camera RMS, per-view residuals, pose covariance.
  double total_sq = 0;
  int total_n = 0;
  std::set<int> instants_used;
  for (size_t k = 0; k < views.size(); ++k) {
    const auto& w = views[k];
    if (!usable[w.camera] || !board_params.count(w.instant)) continue;
    sol.view_residuals.push_back(
        {w.camera, w.instant, static_cast<int>(w.view.ids.size()), view_rms_px[k], w.rejected});
    auto& res = sol.cameras[w.camera];
    if (w.rejected) {
      res.rejected_views++;
      continue;
    }
    res.views++;
    const double sq = view_rms_px[k] * view_rms_px[k] * w.view.ids.size();
    res.rms_px += sq;  // sum of squares for now
    total_sq += sq;
    total_n += static_cast<int>(w.view.ids.size());
    instants_used.insert(w.instant);
  }
  std::vector<int> corners_of(n, 0);
  for (const auto& w : views)
    if (view_used(w)) corners_of[w.camera] += static_cast<int>(w.view.ids.size());
  for (int c = 0; c < n; ++c) {
    auto& res = sol.cameras[c];
    if (!usable[c]) {
      res.rms_px = 0;
      continue;
    }
    res.solved = true;
    res.rms_px = corners_of[c] ? std::sqrt(res.rms_px / corners_of[c]) : 0.0;
    from_intrinsics(intr[c], res.calibration);
    res.T_ref_camera = from_params(cam_params[c].data());
  }
  sol.rms_px = total_n ? std::sqrt(total_sq / total_n) : 0.0;
  sol.instants = static_cast<int>(instants_used.size());

  // Covariance of every camera pose (the reference is fixed: zero), scaled by the residual variance.
  {
    ceres::Problem problem;
    for (auto& w : views) {
      if (!view_used(w)) continue;
      for (size_t i = 0; i < w.view.ids.size(); ++i)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Reprojection, 2, 6, 6, kIntrinsics>(
                                     new Reprojection(object[w.view.ids[i]], w.view.pixels[i])),
                                 nullptr, cam_params[w.camera].data(), board_params[w.instant].data(),
                                 intr[w.camera].data());
    }
    std::vector<std::pair<const double*, const double*>> blocks;
    for (int c = 0; c < n; ++c) {
      if (!usable[c] || !problem.HasParameterBlock(cam_params[c].data())) continue;
      // Refined intrinsics stay free so that their uncertainty reaches the pose's; fixed ones
      // (given or estimated beforehand) count as exact. Only the model's coefficients are free.
      if (!options.refine_intrinsics) {
        problem.SetParameterBlockConstant(intr[c].data());
      } else {
        std::vector<int> fixed;
        for (int k = 4 + static_cast<int>(std::min<size_t>(sol.cameras[c].calibration.D.size(), 8)); k < kIntrinsics;
             ++k)
          fixed.push_back(k);
        if (sol.cameras[c].calibration.distortion_model == "plumb_bob" &&
            std::find(fixed.begin(), fixed.end(), 8) == fixed.end())
          fixed.push_back(8);
        std::sort(fixed.begin(), fixed.end());
        if (!fixed.empty()) problem.SetManifold(intr[c].data(), new ceres::SubsetManifold(kIntrinsics, fixed));
      }
      if (c == ref)
        problem.SetParameterBlockConstant(cam_params[c].data());
      else
        blocks.emplace_back(cam_params[c].data(), cam_params[c].data());
    }
    const int dof = 2 * total_n - 6 * (static_cast<int>(blocks.size()) + static_cast<int>(board_params.size()));
    const double variance = dof > 0 ? total_sq / dof : 1.0;  // per residual component (px^2)
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = 2;
    ceres::Covariance covariance(co);
    if (!blocks.empty() && covariance.Compute(blocks, &problem)) {
      for (int c = 0; c < n; ++c) {
        if (!usable[c] || c == ref) continue;
        double cov[36];
        if (!covariance.GetCovarianceBlock(cam_params[c].data(), cam_params[c].data(), cov)) continue;
        for (int i = 0; i < 3; ++i) {
          sol.cameras[c].rotation_sd_deg[i] = std::sqrt(std::max(0.0, cov[i * 6 + i] * variance)) * 180.0 / M_PI;
          sol.cameras[c].translation_sd_m[i] = std::sqrt(std::max(0.0, cov[(3 + i) * 6 + 3 + i] * variance));
        }
      }
    } else if (!blocks.empty()) {
      sol.errors.push_back("the camera pose covariance could not be computed (a degenerate set of views)");
    }
  }
  return sol;
}

}  // namespace mcl::calib
