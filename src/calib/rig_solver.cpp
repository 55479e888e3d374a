#include "multicam_localization/calib/rig_solver.hpp"

#include "intrinsic_block.hpp"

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
constexpr int kIntrinsics = detail::kIntrinsicBlockSize;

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
    T pixel[2];
    detail::project_normalized(k, p[0] / p[2], p[1] / p[2], pixel);
    residual[0] = pixel[0] - T(u);
    residual[1] = pixel[1] - T(v);
    return true;
  }
  double X, Y, Z, u, v;
};

void from_intrinsics(const std::array<double, kIntrinsics>& k, camera::CameraCalibration& c) {
  detail::set_from_intrinsic_block(k, c);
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

namespace {

// The solver's working state: what each step reads and fills in, in the order of solve_rig.
struct RigWork {
  RigWork(const std::vector<RigCameraInput>& cameras_in, const TargetSpec& target_in, const RigSolveOptions& opts)
      : cameras(cameras_in),
        target(target_in),
        options(opts),
        object(target_in.object_points()),
        n(static_cast<int>(cameras_in.size())),
        usable(cameras_in.size(), true),
        shared(cameras_in.size(), std::vector<int>(cameras_in.size(), 0)),
        T_ref_camera(cameras_in.size()),
        camera_params(cameras_in.size()),
        intrinsics(cameras_in.size()) {
    sol.cameras.resize(cameras.size());
    for (int c = 0; c < n; ++c) sol.cameras[c].name = cameras[c].name;
  }
  const std::vector<RigCameraInput>& cameras;
  const TargetSpec& target;
  const RigSolveOptions& options;
  const std::vector<cv::Point3f> object;
  const int n;
  RigSolution sol;
  std::vector<WorkView> views;
  std::vector<bool> usable;
  std::map<int, std::vector<int>> by_instant;  // instant -> view indices
  std::vector<std::vector<int>> shared;        // board instants each pair of cameras shares
  int ref = -1;
  std::vector<std::optional<Transform>> T_ref_camera;
  std::map<int, std::array<double, 6>> board_params;  // T_ref_board per instant
  std::vector<std::array<double, 6>> camera_params;   // T_ref_camera
  std::vector<std::array<double, kIntrinsics>> intrinsics;
  std::vector<double> view_rms_px;
  double total_sq_px2 = 0;  // squared residuals of the views used, and their corner count
  int total_corners = 0;

  void fail(int c, const std::string& why) {
    sol.cameras[c].solved = false;
    sol.cameras[c].error = why;
    sol.errors.push_back("camera '" + cameras[c].name + "': " + why);
  }
  void drop(int c, const std::string& why) { fail(c, why), usable[c] = false; }
  bool view_used(const WorkView& w) const { return usable[w.camera] && !w.rejected && board_params.count(w.instant); }
};

// The views with enough corners; throws on a camera index or corner id outside the inputs.
std::vector<WorkView> checked_views(const std::vector<RigView>& input_views, int n, const TargetSpec& target,
                                    int min_corners) {
  std::vector<WorkView> views;
  for (const auto& v : input_views) {
    if (v.camera < 0 || v.camera >= n)
      throw std::invalid_argument("a view names camera index " + std::to_string(v.camera));
    for (int id : v.view.ids)
      if (id < 0 || id >= target.corner_count())
        throw std::invalid_argument("a view has corner id " + std::to_string(id) + " outside the target");
    if (static_cast<int>(v.view.ids.size()) < min_corners) continue;
    views.push_back({v.camera, v.instant, v.view, {}, false});
  }
  return views;
}

// Step 1: camera c's intrinsics, given (a supported model) or estimated from its views.
void camera_intrinsics(RigWork& w, int c) {
  auto& res = w.sol.cameras[c];
  if (w.cameras[c].intrinsics) {
    res.calibration = *w.cameras[c].intrinsics;
    const auto& model = res.calibration.distortion_model;
    if (model != "plumb_bob" && model != "rational_polynomial" && !(model == "none" || model.empty()))
      return w.drop(c, "its camera_info uses distortion model '" + model +
                           "'; rig calibration supports plumb_bob and rational_polynomial");
  } else {
    std::vector<int> mine;
    for (size_t i = 0; i < w.views.size(); ++i)
      if (w.views[i].camera == c) mine.push_back(static_cast<int>(i));
    if (mine.size() < 4)
      return w.drop(c, "only " + std::to_string(mine.size()) +
                           " board views (at least 4 are needed to estimate its intrinsics; give --intrinsics or wave "
                           "the board in its view)");
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    const int take = std::min<int>(w.options.max_intrinsic_views, static_cast<int>(mine.size()));
    for (int k = 0; k < take; ++k) {
      const auto& v = w.views[mine[static_cast<size_t>(k) * mine.size() / take]].view;
      obj.push_back(view_object_points(v, w.object));
      img.push_back(v.pixels);
    }
    cv::Mat K, D;
    std::vector<cv::Mat> rv, tv;
    try {
      res.intrinsic_rms_px = cv::calibrateCamera(obj, img, w.cameras[c].image_size, K, D, rv, tv, cv::CALIB_FIX_K3);
    } catch (const cv::Exception& e) {
      return w.drop(c, std::string("intrinsic calibration failed: ") + e.what());
    }
    res.intrinsics_estimated = true;
    auto& cal = res.calibration;
    cal.camera_name = w.cameras[c].name;
    cal.width = w.cameras[c].image_size.width;
    cal.height = w.cameras[c].image_size.height;
    cv::cv2eigen(cv::Matx33d(K), cal.K);
    cal.distortion_model = "plumb_bob";
    cal.D.assign(D.ptr<double>(), D.ptr<double>() + 5);
    cal.set_monocular_projection();
  }
  if (res.calibration.camera_name.empty()) res.calibration.camera_name = w.cameras[c].name;
}

// Step 2: the board pose of every view (both orientations for a chessboard); views without one go.
void pose_boards(RigWork& w) {
  for (auto& v : w.views) {
    if (!w.usable[v.camera]) continue;
    const auto& cal = w.sol.cameras[v.camera].calibration;
    v.T_camera_board[0] = board_pose(v.view, w.target, cal);
    if (w.target.ambiguous_orientation()) v.T_camera_board[1] = board_pose(turned(v.view, w.target), w.target, cal);
  }
  w.views.erase(std::remove_if(w.views.begin(), w.views.end(),
                               [&](const WorkView& v) { return !w.usable[v.camera] || !v.T_camera_board[0]; }),
                w.views.end());
}

// Step 3: the camera graph (shared instants per pair) and the reference, the first listed camera of
// its largest component; cameras outside that component go. Throws when no two cameras are linked.
void link_cameras(RigWork& w) {
  const int n = w.n;
  for (size_t i = 0; i < w.views.size(); ++i) w.by_instant[w.views[i].instant].push_back(static_cast<int>(i));
  for (const auto& [instant, vs] : w.by_instant)
    for (int a : vs)
      for (int b : vs)
        if (w.views[a].camera != w.views[b].camera) w.shared[w.views[a].camera][w.views[b].camera]++;
  std::vector<int> component(n, -1);
  int components = 0;
  for (int c = 0; c < n; ++c) {
    if (component[c] >= 0 || !w.usable[c]) continue;
    std::vector<int> stack = {c};
    component[c] = components;
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      for (int b = 0; b < n; ++b)
        if (w.shared[a][b] > 0 && component[b] < 0) component[b] = components, stack.push_back(b);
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
      if (w.usable[c])
        w.fail(c, "shares no board instant with any other camera (wave the board where two cameras see it at once)");
    throw std::invalid_argument("no two cameras saw the board at the same instant: " +
                                (w.sol.errors.empty() ? std::string("no usable views") : w.sol.errors.front()));
  }
  w.ref = w.sol.reference = ref;
  for (int c = 0; c < n; ++c)
    if (w.usable[c] && component[c] != component[ref])
      w.drop(c, "shares no board instant with '" + w.cameras[ref].name +
                    "' or any camera linked to it (wave the board where this camera and one of those see it at once)");
}

// Step 4: the strongest spanning tree from the reference (Prim, most shared instants first); each
// edge's relative pose is the consensus of its instants.
void chain_cameras(RigWork& w) {
  w.T_ref_camera[w.ref] = Transform::Identity();
  std::vector<int> order = {w.ref};
  while (true) {
    int best_a = -1, best_b = -1;
    for (int a : order)
      for (int b = 0; b < w.n; ++b)
        if (w.usable[b] && !w.T_ref_camera[b] && w.shared[a][b] > 0 &&
            (best_a < 0 || w.shared[a][b] > w.shared[best_a][best_b]))
          best_a = a, best_b = b;
    if (best_a < 0) break;
    std::vector<Transform> candidates;  // T_a_b
    for (const auto& [instant, vs] : w.by_instant)
      for (int va : vs)
        for (int vb : vs)
          if (w.views[va].camera == best_a && w.views[vb].camera == best_b)
            for (const auto& Tb : w.views[vb].T_camera_board)
              if (Tb) candidates.push_back(*w.views[va].T_camera_board[0] * Tb->inverse());
    const auto T_a_b = consensus(candidates, nullptr);
    w.T_ref_camera[best_b] = *w.T_ref_camera[best_a] * *T_a_b;
    order.push_back(best_b);
  }
}

// Step 5: the board pose per instant from the view with most corners; every other view of the
// instant in the orientation that fits it (a chessboard's corner order may be turned).
void pose_instants(RigWork& w) {
  for (auto& [instant, vs] : w.by_instant) {
    int anchor = -1;
    for (int v : vs)
      if (w.usable[w.views[v].camera] && (anchor < 0 || w.views[v].view.ids.size() > w.views[anchor].view.ids.size()))
        anchor = v;
    if (anchor < 0) continue;
    const Transform T_ref_board = *w.T_ref_camera[w.views[anchor].camera] * *w.views[anchor].T_camera_board[0];
    w.board_params[instant] = to_params(T_ref_board);
    for (int v : vs) {
      auto& view = w.views[v];
      if (!w.usable[view.camera] || v == anchor || !w.target.ambiguous_orientation()) continue;
      const auto& cal = w.sol.cameras[view.camera].calibration;
      const Transform T_camera_board = w.T_ref_camera[view.camera]->inverse() * T_ref_board;
      const TargetView other = turned(view.view, w.target);
      if (view_rms(other, w.object, cal, T_camera_board) < view_rms(view.view, w.object, cal, T_camera_board))
        view.view = other;
    }
  }
}

// The intrinsic coefficients the camera's model does not have (and plumb_bob's k3, fixed at 0 when
// estimated): they stay constant when intrinsics are refined.
std::vector<int> fixed_intrinsics(const camera::CameraCalibration& cal) {
  std::vector<int> fixed;
  for (int k = 4 + static_cast<int>(std::min<size_t>(cal.D.size(), 8)); k < kIntrinsics; ++k) fixed.push_back(k);
  if (cal.distortion_model == "plumb_bob") fixed.push_back(8);
  std::sort(fixed.begin(), fixed.end());
  fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  return fixed;
}

// The reprojection of every corner of every used view, with the reference's pose constant and the
// intrinsics constant or free in their model's coefficients. Returns the cameras in the problem.
std::vector<int> build_problem(RigWork& w, ceres::Problem& problem, double huber_px) {
  for (auto& v : w.views) {
    if (!w.view_used(v)) continue;
    double* board = w.board_params[v.instant].data();
    for (size_t i = 0; i < v.view.ids.size(); ++i) {
      auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 6, 6, kIntrinsics>(
          new Reprojection(w.object[v.view.ids[i]], v.view.pixels[i]));
      problem.AddResidualBlock(cost, huber_px > 0 ? new ceres::HuberLoss(huber_px) : nullptr,
                               w.camera_params[v.camera].data(), board, w.intrinsics[v.camera].data());
    }
  }
  std::vector<int> present;
  for (int c = 0; c < w.n; ++c) {
    if (!w.usable[c] || !problem.HasParameterBlock(w.camera_params[c].data())) continue;
    present.push_back(c);
    if (c == w.ref) problem.SetParameterBlockConstant(w.camera_params[c].data());
    if (!w.options.refine_intrinsics) {
      problem.SetParameterBlockConstant(w.intrinsics[c].data());
    } else if (const auto fixed = fixed_intrinsics(w.sol.cameras[c].calibration); !fixed.empty()) {
      problem.SetManifold(w.intrinsics[c].data(), new ceres::SubsetManifold(kIntrinsics, fixed));
    }
  }
  return present;
}

// Each view's RMS with the current parameters; returns those of the views not rejected.
std::vector<double> measure_views(RigWork& w) {
  std::vector<double> used_rms;
  for (size_t k = 0; k < w.views.size(); ++k) {
    auto& v = w.views[k];
    if (!w.usable[v.camera] || !w.board_params.count(v.instant)) continue;
    camera::CameraCalibration cal = w.sol.cameras[v.camera].calibration;
    from_intrinsics(w.intrinsics[v.camera], cal);
    const Transform T_camera_board =
        from_params(w.camera_params[v.camera].data()).inverse() * from_params(w.board_params[v.instant].data());
    w.view_rms_px[k] = view_rms(v.view, w.object, cal, T_camera_board);
    if (!v.rejected) used_rms.push_back(w.view_rms_px[k]);
  }
  return used_rms;
}

// Step 6: bundle adjustment; views far above the median RMS are removed and the adjustment rerun.
void bundle_adjust(RigWork& w) {
  for (int c = 0; c < w.n; ++c)
    if (w.usable[c])
      w.camera_params[c] = to_params(*w.T_ref_camera[c]),
      w.intrinsics[c] = detail::intrinsic_block(w.sol.cameras[c].calibration);
  w.view_rms_px.assign(w.views.size(), 0.0);
  for (int round = 0;; ++round) {
    ceres::Problem problem;
    build_problem(w, problem, w.options.huber_px);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.max_num_iterations = w.options.max_iterations;
    so.num_threads = 2;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    w.sol.iterations += static_cast<int>(summary.iterations.size());
    std::vector<double> used_rms = measure_views(w);
    if (round >= w.options.max_rejection_rounds || w.options.outlier_factor <= 0 || used_rms.empty()) break;
    std::nth_element(used_rms.begin(), used_rms.begin() + used_rms.size() / 2, used_rms.end());
    const double limit =
        std::max(w.options.outlier_factor * used_rms[used_rms.size() / 2], w.options.outlier_min_rms_px);
    bool changed = false;
    for (size_t k = 0; k < w.views.size(); ++k)
      if (w.view_used(w.views[k]) && w.view_rms_px[k] > limit) w.views[k].rejected = changed = true;
    if (!changed) break;
  }
}

// Step 7: per-camera RMS, per-view residuals and the solved cameras' parameters.
void collect_results(RigWork& w) {
  RigSolution& sol = w.sol;
  std::set<int> instants_used;
  std::vector<int> corners_of(w.n, 0);
  for (size_t k = 0; k < w.views.size(); ++k) {
    const auto& v = w.views[k];
    if (!w.usable[v.camera] || !w.board_params.count(v.instant)) continue;
    sol.view_residuals.push_back(
        {v.camera, v.instant, static_cast<int>(v.view.ids.size()), w.view_rms_px[k], v.rejected});
    auto& res = sol.cameras[v.camera];
    if (v.rejected) {
      res.rejected_views++;
      continue;
    }
    res.views++;
    const double sq = w.view_rms_px[k] * w.view_rms_px[k] * v.view.ids.size();
    res.rms_px += sq;  // sum of squares for now
    w.total_sq_px2 += sq;
    w.total_corners += static_cast<int>(v.view.ids.size());
    corners_of[v.camera] += static_cast<int>(v.view.ids.size());
    instants_used.insert(v.instant);
  }
  for (int c = 0; c < w.n; ++c) {
    auto& res = sol.cameras[c];
    if (!w.usable[c]) {
      res.rms_px = 0;
      continue;
    }
    res.solved = true;
    res.rms_px = corners_of[c] ? std::sqrt(res.rms_px / corners_of[c]) : 0.0;
    from_intrinsics(w.intrinsics[c], res.calibration);
    res.T_ref_camera = from_params(w.camera_params[c].data());
  }
  sol.rms_px = w.total_corners ? std::sqrt(w.total_sq_px2 / w.total_corners) : 0.0;
  sol.instants = static_cast<int>(instants_used.size());
}

// The covariance of every camera pose (the reference is fixed: zero), scaled by the residual
// variance. Refined intrinsics stay free so that their uncertainty reaches the pose's; fixed ones
// (given or estimated beforehand) count as exact.
void pose_covariances(RigWork& w) {
  ceres::Problem problem;
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int c : build_problem(w, problem, 0.0))
    if (c != w.ref) blocks.emplace_back(w.camera_params[c].data(), w.camera_params[c].data());
  const int dof = 2 * w.total_corners - 6 * (static_cast<int>(blocks.size()) + static_cast<int>(w.board_params.size()));
  const double variance = dof > 0 ? w.total_sq_px2 / dof : 1.0;  // per residual component (px^2)
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.num_threads = 2;
  ceres::Covariance covariance(co);
  if (blocks.empty()) return;
  if (!covariance.Compute(blocks, &problem)) {
    w.sol.errors.push_back("the camera pose covariance could not be computed (a degenerate set of views)");
    return;
  }
  for (int c = 0; c < w.n; ++c) {
    if (!w.usable[c] || c == w.ref) continue;
    double cov[36];
    if (!covariance.GetCovarianceBlock(w.camera_params[c].data(), w.camera_params[c].data(), cov)) continue;
    for (int i = 0; i < 3; ++i) {
      w.sol.cameras[c].rotation_sd_deg[i] = std::sqrt(std::max(0.0, cov[i * 6 + i] * variance)) * 180.0 / M_PI;
      w.sol.cameras[c].translation_sd_m[i] = std::sqrt(std::max(0.0, cov[(3 + i) * 6 + 3 + i] * variance));
    }
  }
}

}  // namespace

RigSolution solve_rig(const std::vector<RigCameraInput>& cameras, const std::vector<RigView>& input_views,
                      const TargetSpec& target, const RigSolveOptions& options) {
  if (cameras.size() < 2) throw std::invalid_argument("rig calibration needs at least two cameras");
  RigWork work(cameras, target, options);
  work.views = checked_views(input_views, work.n, target, options.min_corners);
  for (int c = 0; c < work.n; ++c) camera_intrinsics(work, c);
  pose_boards(work);
  link_cameras(work);
  chain_cameras(work);
  pose_instants(work);
  bundle_adjust(work);
  collect_results(work);
  pose_covariances(work);
  return work.sol;
}

geometry::RigCamera rig_camera_in_map(const RigCameraResult& camera, const Transform& T_map_ref,
                                      const std::string& frame_id) {
  geometry::RigCamera rc;
  rc.calibration = camera.calibration;
  rc.frame_id = frame_id;
  rc.view.name = camera.name;
  rc.view.camera = camera.calibration.pinhole();
  rc.view.T_map_camera = T_map_ref * camera.T_ref_camera;
  const Eigen::Matrix3d R = T_map_ref.linear();
  const Eigen::Vector3d rotation_sd_rad = camera.rotation_sd_deg * M_PI / 180.0;
  rc.view.pose_covariance.block<3, 3>(0, 0) = R * camera.translation_sd_m.cwiseAbs2().asDiagonal() * R.transpose();
  rc.view.pose_covariance.block<3, 3>(3, 3) = R * rotation_sd_rad.cwiseAbs2().asDiagonal() * R.transpose();
  return rc;
}

}  // namespace mcl::calib
