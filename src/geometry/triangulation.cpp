#include "multicam_localization/geometry/triangulation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>

namespace mcl::geometry {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct CameraFrame {
  Eigen::Matrix3d R_camera_map;
  Eigen::Vector3d t_camera_map;
};

CameraFrame camera_frame(const CameraView& view) {
  const Eigen::Matrix3d R = view.T_map_camera.linear();
  return {R.transpose(), -R.transpose() * view.T_map_camera.translation()};
}

bool valid_index(const std::vector<CameraView>& views, const PixelObservation& o) {
  return o.camera >= 0 && o.camera < static_cast<int>(views.size());
}

// Two DLT rows (x P3 - P1, y P3 - P2) of one observation, each scaled to unit norm so that every
// camera counts alike whatever its distance (Hartley-Zisserman's advice for the linear method).
bool dlt_rows(const CameraView& view, const PixelObservation& o, Eigen::Matrix<double, 2, 4>& rows) {
  const auto xy = view.camera.undistort_pixel(o.pixel);
  if (!xy) return false;
  const CameraFrame f = camera_frame(view);
  Eigen::Matrix<double, 3, 4> P;
  P << f.R_camera_map, f.t_camera_map;
  rows.row(0) = xy->x() * P.row(2) - P.row(0);
  rows.row(1) = xy->y() * P.row(2) - P.row(1);
  for (int r = 0; r < 2; ++r) {
    const double n = rows.row(r).norm();
    if (!(n > 0)) return false;
    rows.row(r) /= n;
  }
  return true;
}

// Pixel residual and its Jacobian d(pixel)/d(point_map); false when the point is not in front.
bool residual_and_jacobian(const CameraView& view, const PixelObservation& o, const Eigen::Vector3d& X,
                           Eigen::Vector2d& r, Eigen::Matrix<double, 2, 3>& J) {
  const CameraFrame f = camera_frame(view);
  const Eigen::Vector3d p = f.R_camera_map * X + f.t_camera_map;
  if (!(p.z() > 1e-9)) return false;
  const auto uv = view.camera.project(p);
  if (!uv) return false;
  r = o.pixel - *uv;
  J = view.camera.project_jacobian(p) * f.R_camera_map;
  return true;
}

int unknowns(const TriangulationOptions& options) { return options.fixed_height_m ? 2 : 3; }

std::optional<Eigen::Matrix2d> safe_inverse2(const Eigen::Matrix2d& S) {
  const double det = S.determinant();
  if (!(det > 0) || !std::isfinite(det)) return std::nullopt;
  return S.inverse();
}

// Inverse of the information restricted to the free unknowns, embedded in 3x3.
std::optional<Eigen::Matrix3d> invert_information(const Eigen::Matrix3d& H, const TriangulationOptions& options) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  if (options.fixed_height_m) {
    const Eigen::Matrix2d H2 = H.topLeftCorner<2, 2>();
    // Relative test: information singular to working precision means a direction is unobservable.
    if (!(H2.determinant() > 1e-12 * H2.squaredNorm())) return std::nullopt;
    C.topLeftCorner<2, 2>() = H2.inverse();
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(H);
    if (es.info() != Eigen::Success) return std::nullopt;
    const Eigen::Vector3d ev = es.eigenvalues();
    if (!(ev.minCoeff() > 1e-9 * ev.maxCoeff()) || !(ev.maxCoeff() > 0)) return std::nullopt;
    C = es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  }
  return C;
}

TriangulationResult failure(std::string reason) {
  TriangulationResult r;
  r.ok = false;
  r.error = std::move(reason);
  return r;
}

std::optional<Eigen::Vector3d> linear_estimate(const std::vector<CameraView>& views,
                                               const std::vector<PixelObservation>& obs,
                                               const TriangulationOptions& options) {
  return options.fixed_height_m ? triangulate_dlt_fixed_height(views, obs, *options.fixed_height_m)
                                : triangulate_dlt(views, obs);
}

// Whitened squared residual of one observation against a point estimate with covariance C:
// r^T (S + J C J^T)^-1 r, the innovation test used when the estimate did not use this observation.
double innovation_chi2(const CameraView& view, const PixelObservation& o, const Eigen::Vector3d& X,
                       const Eigen::Matrix3d& C, const TriangulationOptions& options) {
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 3> J;
  if (!residual_and_jacobian(view, o, X, r, J)) return kInf;
  const Eigen::Matrix2d S = effective_covariance_px2(view, o, X, options) + J * C * J.transpose();
  const auto W = safe_inverse2(S);
  if (!W) return kInf;
  return r.dot(*W * r);
}

std::vector<PixelObservation> select(const std::vector<PixelObservation>& obs, const std::vector<int>& idx) {
  std::vector<PixelObservation> out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(obs[i]);
  return out;
}

TriangulationResult fit(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                        const TriangulationOptions& options) {
  const auto X0 = linear_estimate(views, obs, options);
  if (!X0) return failure("the linear triangulation is degenerate (rays parallel or points not undistortable)");
  return refine_point(views, obs, *X0, options);
}

}  // namespace

std::optional<Eigen::Vector3d> triangulate_dlt(const std::vector<CameraView>& views,
                                               const std::vector<PixelObservation>& observations) {
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
  int used = 0;
  for (const auto& o : observations) {
    if (!valid_index(views, o)) continue;
    Eigen::Matrix<double, 2, 4> rows;
    if (!dlt_rows(views[o.camera], o, rows)) continue;
    AtA.noalias() += rows.transpose() * rows;
    ++used;
  }
  if (used < 2) return std::nullopt;
  // Null vector of A = eigenvector of A^T A with the smallest eigenvalue (same as the SVD's last
  // right singular vector; the 4x4 eigen-solve is cheaper than an SVD of the 2N x 4 matrix).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(AtA);
  if (es.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector4d v = es.eigenvectors().col(0);
  if (!(std::abs(v(3)) > 1e-12)) return std::nullopt;  // point at infinity: parallel rays
  const Eigen::Vector3d X = v.head<3>() / v(3);
  if (!X.allFinite()) return std::nullopt;
  return X;
}

std::optional<Eigen::Vector3d> triangulate_dlt_fixed_height(const std::vector<CameraView>& views,
                                                            const std::vector<PixelObservation>& observations,
                                                            double height_m) {
  Eigen::Matrix2d AtA = Eigen::Matrix2d::Zero();
  Eigen::Vector2d Atb = Eigen::Vector2d::Zero();
  int used = 0;
  for (const auto& o : observations) {
    if (!valid_index(views, o)) continue;
    Eigen::Matrix<double, 2, 4> rows;
    if (!dlt_rows(views[o.camera], o, rows)) continue;
    // a1 x + a2 y = -(a3 z + a4)
    const Eigen::Matrix2d A = rows.leftCols<2>();
    const Eigen::Vector2d b = -(rows.col(2) * height_m + rows.col(3));
    AtA.noalias() += A.transpose() * A;
    Atb.noalias() += A.transpose() * b;
    ++used;
  }
  if (used < 1) return std::nullopt;
  if (!(AtA.determinant() > 1e-12 * AtA.squaredNorm())) return std::nullopt;
  const Eigen::Vector2d xy = AtA.inverse() * Atb;
  if (!xy.allFinite()) return std::nullopt;
  return Eigen::Vector3d(xy.x(), xy.y(), height_m);
}

Eigen::Matrix2d effective_covariance_px2(const CameraView& view, const PixelObservation& o, const Eigen::Vector3d& X,
                                         const TriangulationOptions& options) {
  Eigen::Matrix2d S = o.covariance_px2;
  if (S.isZero(0.0) || !S.allFinite()) {
    S = Eigen::Matrix2d::Identity() * options.default_pixel_sigma_px * options.default_pixel_sigma_px;
  }
  if (options.use_pose_covariance && !view.pose_covariance.isZero(0.0)) {
    const CameraFrame f = camera_frame(view);
    const Eigen::Vector3d p = f.R_camera_map * X + f.t_camera_map;
    if (p.z() > 1e-9) {
      // p_camera = R'^T (X - c') with c' = c + dc, R' = Exp(dtheta) R:
      // d p_camera / d dc = -R^T, d p_camera / d dtheta = R^T [X - c]_x.
      const Eigen::Vector3d c = view.T_map_camera.translation();
      Eigen::Matrix<double, 3, 6> Jpose;
      Jpose.leftCols<3>() = -f.R_camera_map;
      Jpose.rightCols<3>() = f.R_camera_map * skew(X - c);
      const Eigen::Matrix<double, 2, 6> Jpix = view.camera.project_jacobian(p) * Jpose;
      S += Jpix * view.pose_covariance * Jpix.transpose();
    }
  }
  return S;
}

Eigen::Matrix3d fisher_information(const std::vector<CameraView>& views,
                                   const std::vector<PixelObservation>& observations, const Eigen::Vector3d& X,
                                   const TriangulationOptions& options) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const auto& o : observations) {
    if (!valid_index(views, o)) continue;
    const CameraFrame f = camera_frame(views[o.camera]);
    const Eigen::Vector3d p = f.R_camera_map * X + f.t_camera_map;
    if (!(p.z() > 1e-9)) continue;
    const Eigen::Matrix<double, 2, 3> J = views[o.camera].camera.project_jacobian(p) * f.R_camera_map;
    const auto W = safe_inverse2(effective_covariance_px2(views[o.camera], o, X, options));
    if (!W) continue;
    H.noalias() += J.transpose() * *W * J;
  }
  if (options.fixed_height_m) {
    H.row(2).setZero();
    H.col(2).setZero();
  }
  return H;
}

std::optional<Eigen::Matrix3d> predicted_covariance(const std::vector<CameraView>& views,
                                                    const std::vector<PixelObservation>& observations,
                                                    const Eigen::Vector3d& X, const TriangulationOptions& options) {
  return invert_information(fisher_information(views, observations, X, options), options);
}

std::optional<Eigen::Matrix3d> cramer_rao_bound(const std::vector<CameraView>& views, const Eigen::Vector3d& X,
                                                double sigma_px, const TriangulationOptions& options) {
  std::vector<PixelObservation> seen;
  for (size_t i = 0; i < views.size(); ++i) {
    const CameraFrame f = camera_frame(views[i]);
    const Eigen::Vector3d p = f.R_camera_map * X + f.t_camera_map;
    if (!(p.z() > 1e-9)) continue;
    const auto uv = views[i].camera.project(p);
    if (!uv || !views[i].camera.in_image(*uv)) continue;
    PixelObservation o;
    o.camera = static_cast<int>(i);
    o.pixel = *uv;
    o.covariance_px2 = Eigen::Matrix2d::Identity() * sigma_px * sigma_px;
    seen.push_back(o);
  }
  if (seen.size() < 2) return std::nullopt;
  return predicted_covariance(views, seen, X, options);
}

namespace {

// Weights (inverse pixel covariances) of the observations at X, in `W`; a failure when an
// observation names no configured camera or its covariance is not positive definite.
std::optional<TriangulationResult> observation_weights(const std::vector<CameraView>& views,
                                                       const std::vector<PixelObservation>& obs,
                                                       const Eigen::Vector3d& X, const TriangulationOptions& options,
                                                       std::vector<Eigen::Matrix2d>& W) {
  W.resize(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    if (!valid_index(views, obs[i]))
      return failure("observation refers to camera " + std::to_string(obs[i].camera) + " but only " +
                     std::to_string(views.size()) + " are configured");
    const auto w = safe_inverse2(effective_covariance_px2(views[obs[i].camera], obs[i], X, options));
    if (!w)
      return failure("observation covariance of camera " + std::to_string(obs[i].camera) + " is not positive definite");
    W[i] = *w;
  }
  return std::nullopt;
}

// The weighted least-squares problem refine_point minimises, its weights held fixed.
struct WeightedReprojection {
  const std::vector<CameraView>& views;
  const std::vector<PixelObservation>& obs;
  const std::vector<Eigen::Matrix2d>& W;

  // Sum of r^T W r at P, with the Gauss-Newton information H and gradient g when asked for;
  // infinity when P is behind a camera.
  double cost(const Eigen::Vector3d& P, Eigen::Matrix3d* H, Eigen::Vector3d* g) const {
    double total = 0;
    if (H) H->setZero();
    if (g) g->setZero();
    for (size_t i = 0; i < obs.size(); ++i) {
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, 3> J;
      if (!residual_and_jacobian(views[obs[i].camera], obs[i], P, r, J)) return kInf;
      total += r.dot(W[i] * r);
      if (H) H->noalias() += J.transpose() * W[i] * J;
      if (g) g->noalias() += J.transpose() * W[i] * r;
    }
    return total;
  }
};

// The damped Gauss-Newton step over the n free unknowns; nullopt when the damped system is singular.
std::optional<Eigen::Vector3d> damped_step(const Eigen::Matrix3d& H, const Eigen::Vector3d& g, double lambda, int n) {
  Eigen::Vector3d step = Eigen::Vector3d::Zero();
  Eigen::Matrix3d A = H;
  A.diagonal() *= (1.0 + lambda);
  if (n == 2) {
    const Eigen::Matrix2d A2 = A.topLeftCorner<2, 2>();
    if (!(A2.determinant() > 0)) return std::nullopt;
    step.head<2>() = A2.inverse() * g.head<2>();
  } else {
    Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    if (ldlt.info() != Eigen::Success) return std::nullopt;
    step = ldlt.solve(g);
  }
  return step;
}

// The iterate of refine_point's minimisation with its cost, information and gradient.
struct LevenbergMarquardtState {
  Eigen::Vector3d X;
  Eigen::Matrix3d H;
  Eigen::Vector3d g;
  double cost = 0;
  double lambda = 1e-4;
  int iterations = 0;
  bool converged = false;
};

// One iteration: raise the damping (at most 8 tries) until a step does not increase the cost, then
// take it. False when no step was taken.
bool levenberg_marquardt_iteration(const WeightedReprojection& problem, int n, LevenbergMarquardtState& s) {
  for (int attempt = 0; attempt < 8; ++attempt) {
    const auto step = damped_step(s.H, s.g, s.lambda, n);
    if (!step) return false;
    const Eigen::Vector3d X_new = s.X + *step;
    Eigen::Matrix3d H_new;
    Eigen::Vector3d g_new;
    const double cost_new = problem.cost(X_new, &H_new, &g_new);
    if (cost_new <= s.cost) {
      s.converged = step->norm() < 1e-10 || s.cost - cost_new < 1e-12 * (1.0 + s.cost);
      s.X = X_new;
      s.H = H_new;
      s.g = g_new;
      s.cost = cost_new;
      s.lambda = std::max(s.lambda * 0.1, 1e-9);
      return true;
    }
    s.lambda *= 10.0;
  }
  return false;
}

// The result at the refined point X: its predicted covariance, and each observation's residual.
TriangulationResult refined_result(const WeightedReprojection& problem, const Eigen::Vector3d& X, int iterations,
                                   const TriangulationOptions& options) {
  const auto& views = problem.views;
  const auto& obs = problem.obs;
  TriangulationResult res;
  const auto C = predicted_covariance(views, obs, X, options);
  if (!C) return failure("the cameras used do not determine the point (rays nearly parallel or too few cameras)");
  res.ok = true;
  res.position_map = X;
  res.covariance_m2 = *C;
  res.iterations = iterations;
  res.chi2 = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 3> J;
    residual_and_jacobian(views[obs[i].camera], obs[i], X, r, J);
    res.used_cameras.push_back(obs[i].camera);
    res.residuals_px.push_back(r.norm());
    res.chi2 += r.dot(problem.W[i] * r);
  }
  return res;
}

}  // namespace

TriangulationResult refine_point(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                                 const Eigen::Vector3d& initial, const TriangulationOptions& options) {
  const int n = unknowns(options);
  LevenbergMarquardtState s;
  s.X = initial;
  if (options.fixed_height_m) s.X.z() = *options.fixed_height_m;

  // Weights at the initial point: the pose term varies slowly with X, and fixing W keeps the
  // cost a plain weighted least-squares problem that LM decreases monotonically.
  std::vector<Eigen::Matrix2d> W;
  if (auto failed = observation_weights(views, obs, s.X, options, W)) return std::move(*failed);
  const WeightedReprojection problem{views, obs, W};

  s.cost = problem.cost(s.X, &s.H, &s.g);
  if (!std::isfinite(s.cost)) return failure("the initial estimate is behind a camera that sees the target");
  while (!s.converged && s.iterations < options.max_iterations) {
    ++s.iterations;
    if (!levenberg_marquardt_iteration(problem, n, s)) break;
  }
  return refined_result(problem, s.X, s.iterations, options);
}

bool at_expected_height(const TriangulationOptions& options, const Eigen::Vector3d& point_map) {
  if (!options.expected_height_m || options.fixed_height_m) return true;
  return std::abs(point_map.z() - *options.expected_height_m) <= options.height_gate_m;
}

namespace {

// The observations that can be used (finite, undistortable), the cameras left out in `rejected`;
// a failure when an observation names no configured camera or a camera has several.
std::optional<TriangulationResult> usable_observations(const std::vector<CameraView>& views,
                                                       const std::vector<PixelObservation>& observations,
                                                       std::vector<PixelObservation>& obs, std::vector<int>& rejected) {
  std::vector<bool> seen(views.size(), false);
  for (const auto& o : observations) {
    if (!valid_index(views, o))
      return failure("observation refers to camera " + std::to_string(o.camera) + " but only " +
                     std::to_string(views.size()) + " cameras are configured");
    if (seen[o.camera])
      return failure("camera " + std::to_string(o.camera) +
                     " has several observations of the target: resolve them with associate() first");
    seen[o.camera] = true;
    if (!o.pixel.allFinite() || !views[o.camera].camera.undistort_pixel(o.pixel)) {
      rejected.push_back(o.camera);
      continue;
    }
    obs.push_back(o);
  }
  return std::nullopt;
}

// Whether every observation in idx passes the chi-square gate and the pixel cap at r's point.
bool passes_gate(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                 const TriangulationOptions& options, const TriangulationResult& r, const std::vector<int>& idx) {
  if (!r.ok) return false;
  for (int i : idx) {
    const auto& o = obs[i];
    Eigen::Vector2d res;
    Eigen::Matrix<double, 2, 3> J;
    if (!residual_and_jacobian(views[o.camera], o, r.position_map, res, J)) return false;
    const auto W = safe_inverse2(effective_covariance_px2(views[o.camera], o, r.position_map, options));
    if (!W || res.dot(*W * res) > options.gate_chi2 || res.norm() > options.max_reprojection_error_px) return false;
  }
  return true;
}

// RANSAC over camera pairs (exhaustive: at most 28 pairs for 8 cameras). A pair's estimate
// predicts every other camera's pixel with covariance S + J C J^T; consistent cameras are inliers.
// Returns the largest consensus (lowest chi2 among equals), empty when no pair is consistent.
std::vector<int> ransac_inliers(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                                const TriangulationOptions& options) {
  TriangulationOptions pair_options = options;
  pair_options.max_iterations = 5;
  std::vector<int> best;
  double best_chi2 = kInf;
  for (size_t a = 0; a < obs.size(); ++a) {
    for (size_t b = a + 1; b < obs.size(); ++b) {
      const std::vector<PixelObservation> pair{obs[a], obs[b]};
      const TriangulationResult est = fit(views, pair, pair_options);
      if (!est.ok || est.chi2 > options.gate_chi2 || !at_expected_height(options, est.position_map)) continue;
      std::vector<int> support;
      double chi2 = est.chi2;
      for (size_t k = 0; k < obs.size(); ++k) {
        if (k == a || k == b) {
          support.push_back(static_cast<int>(k));
          continue;
        }
        const double c = innovation_chi2(views[obs[k].camera], obs[k], est.position_map, est.covariance_m2, options);
        if (c <= options.gate_chi2) {
          support.push_back(static_cast<int>(k));
          chi2 += c;
        }
      }
      if (support.size() > best.size() || (support.size() == best.size() && chi2 < best_chi2)) {
        best = support;
        best_chi2 = chi2;
      }
    }
  }
  return best;
}

// While an observation of `inliers` fails the gate, drops the one whose removal best restores
// consistency (an outlier drags the estimate toward itself, so its own residual is not always the
// largest). Returns the fit on the remaining inliers, or a failure naming why; on the "cameras
// disagree" failure the remaining inliers are added to `rejected`.
TriangulationResult drop_outliers(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                                  const TriangulationOptions& options, int min_cameras, TriangulationResult res,
                                  std::vector<int>& inliers, std::vector<int>& rejected, bool& disagree) {
  disagree = false;
  while (true) {
    if (!res.ok) return res;
    if (passes_gate(views, obs, options, res, inliers)) return res;
    if (static_cast<int>(inliers.size()) <= min_cameras) {
      auto r = failure("the cameras disagree: reprojection residuals fail the chi-square gate (chi2 " +
                       std::to_string(res.chi2) + ") and no consistent subset of " + std::to_string(min_cameras) +
                       " cameras remains; check the extrinsic calibration");
      for (int i : inliers) rejected.push_back(obs[i].camera);
      disagree = true;
      return r;
    }
    double best_chi2 = kInf;
    size_t drop = 0;
    TriangulationResult best_fit;
    for (size_t i = 0; i < inliers.size(); ++i) {
      std::vector<int> rest = inliers;
      rest.erase(rest.begin() + static_cast<long>(i));
      TriangulationResult f = fit(views, select(obs, rest), options);
      if (f.ok && f.chi2 < best_chi2) {
        best_chi2 = f.chi2;
        drop = i;
        best_fit = f;
      }
    }
    if (!std::isfinite(best_chi2)) return failure("no subset of the cameras gives a determined point");
    inliers.erase(inliers.begin() + static_cast<long>(drop));
    res = best_fit;
  }
}

// SubsetPolicy other than AllWeighted: the subset of the inliers with the smallest predicted
// variance (trace of the covariance), refitted; `res` when no subset qualifies or its fit fails.
TriangulationResult best_subset(const std::vector<CameraView>& views, const std::vector<PixelObservation>& obs,
                                const TriangulationOptions& options, int min_cameras, const std::vector<int>& inliers,
                                const TriangulationResult& res) {
  // Fisher information is additive: precompute each inlier's at the estimate, then search.
  std::vector<Eigen::Matrix3d> info(inliers.size());
  for (size_t i = 0; i < inliers.size(); ++i)
    info[i] = fisher_information(views, {obs[inliers[i]]}, res.position_map, options);
  const size_t m = inliers.size();
  const size_t limit = options.subset == SubsetPolicy::kBestPredictedPair
                           ? 2
                           : (options.max_cameras > 0 ? static_cast<size_t>(options.max_cameras) : m);
  double best_trace = kInf;
  unsigned best_mask = 0;
  for (unsigned mask = 0; mask < (1u << m); ++mask) {
    const size_t count = static_cast<size_t>(__builtin_popcount(mask));
    if (count < 2 || count > limit || count < static_cast<size_t>(min_cameras)) continue;
    if (options.subset == SubsetPolicy::kBestPredictedPair && count != 2) continue;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < m; ++i)
      if (mask & (1u << i)) H += info[i];
    const auto C = invert_information(H, options);
    if (C && C->trace() < best_trace) {
      best_trace = C->trace();
      best_mask = mask;
    }
  }
  if (best_mask == 0) return res;
  std::vector<int> chosen;
  for (size_t i = 0; i < m; ++i)
    if (best_mask & (1u << i)) chosen.push_back(inliers[i]);
  TriangulationResult sub = fit(views, select(obs, chosen), options);
  return sub.ok ? sub : res;
}

}  // namespace

// Usable observations -> one fit on all; when that fails the gate, RANSAC over pairs and the
// refit on the consensus -> outliers dropped one at a time -> optionally the best subset.
TriangulationResult triangulate(const std::vector<CameraView>& views, const std::vector<PixelObservation>& observations,
                                const TriangulationOptions& options) {
  const int min_cameras = std::max(2, options.min_cameras);
  std::vector<PixelObservation> obs;
  std::vector<int> rejected;
  if (auto bad = usable_observations(views, observations, obs, rejected)) return *bad;
  if (static_cast<int>(obs.size()) < min_cameras) {
    auto r = failure("not enough cameras see the target: " + std::to_string(obs.size()) +
                     " camera(s) usable, at least " + std::to_string(min_cameras) +
                     " needed (check that the target is visible and the cameras are publishing)");
    r.rejected_cameras = rejected;
    return r;
  }

  std::vector<int> inliers(obs.size());
  std::iota(inliers.begin(), inliers.end(), 0);
  // First the fit on every camera: when all of them pass the gate it is already the largest
  // consensus, and RANSAC (the costly part) is only run when something is inconsistent.
  TriangulationResult res = fit(views, obs, options);
  const bool consistent = passes_gate(views, obs, options, res, inliers);
  if (!consistent && options.ransac && static_cast<int>(obs.size()) >= std::max(3, options.ransac_min_cameras)) {
    const std::vector<int> best = ransac_inliers(views, obs, options);
    if (best.size() >= 2) inliers = best;
  }
  if (!consistent && inliers.size() != obs.size()) res = fit(views, select(obs, inliers), options);
  bool disagree = false;
  res = drop_outliers(views, obs, options, min_cameras, res, inliers, rejected, disagree);
  if (disagree) {
    res.rejected_cameras = rejected;
    return res;
  }
  for (size_t k = 0; k < obs.size(); ++k) {
    if (std::find(inliers.begin(), inliers.end(), static_cast<int>(k)) == inliers.end())
      rejected.push_back(obs[k].camera);
  }
  if (!res.ok) {
    res.rejected_cameras = rejected;
    return res;
  }
  if (options.subset != SubsetPolicy::kAllWeighted && inliers.size() > 2)
    res = best_subset(views, obs, options, min_cameras, inliers, res);
  if (!at_expected_height(options, res.position_map)) {
    std::ostringstream why;
    why << std::fixed << std::setprecision(2) << "the cameras agree on a point at height " << res.position_map.z()
        << " m, over height_gate_m " << options.height_gate_m << " m from the target's " << *options.expected_height_m
        << " m: another object of the target's colour, not the target";
    auto r = failure(why.str());
    r.rejected_cameras = rejected;
    r.off_height = true;
    return r;
  }
  res.rejected_cameras = rejected;
  return res;
}

std::vector<PixelObservation> associate(const std::vector<CameraView>& views,
                                        const std::vector<std::vector<PixelObservation>>& candidates,
                                        const TriangulationOptions& options) {
  TriangulationOptions pair_options = options;
  pair_options.max_iterations = 5;
  std::vector<PixelObservation> best;
  double best_chi2 = kInf;
  const size_t n = candidates.size();
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = a + 1; b < n; ++b) {
      for (const auto& oa : candidates[a]) {
        for (const auto& ob : candidates[b]) {
          if (!valid_index(views, oa) || !valid_index(views, ob)) continue;
          // Epipolar consistency: the two rays must meet within the pixel noise.
          const TriangulationResult est = fit(views, {oa, ob}, pair_options);
          if (!est.ok || est.chi2 > options.gate_chi2 || !at_expected_height(options, est.position_map)) continue;
          std::vector<PixelObservation> chosen{oa, ob};
          double chi2 = est.chi2;
          for (size_t k = 0; k < n; ++k) {
            if (k == a || k == b) continue;
            double best_k = kInf;
            const PixelObservation* pick = nullptr;
            for (const auto& ok : candidates[k]) {
              if (!valid_index(views, ok)) continue;
              const double c = innovation_chi2(views[ok.camera], ok, est.position_map, est.covariance_m2, options);
              if (c < best_k) {
                best_k = c;
                pick = &ok;
              }
            }
            if (pick && best_k <= options.gate_chi2) {
              chosen.push_back(*pick);
              chi2 += best_k;
            }
          }
          if (chosen.size() > best.size() || (chosen.size() == best.size() && chi2 < best_chi2)) {
            best = chosen;
            best_chi2 = chi2;
          }
        }
      }
    }
  }
  std::sort(best.begin(), best.end(), [](const auto& x, const auto& y) { return x.camera < y.camera; });
  return best;
}

Eigen::Vector2d sphere_centroid_offset_px(const camera::PinholeCamera& camera, const Eigen::Vector3d& c,
                                          double radius_m) {
  const double d = c.norm();
  if (!(d > radius_m) || !(c.z() > 0)) return Eigen::Vector2d::Zero();
  const double lateral = c.head<2>().norm();
  const double theta = std::atan2(lateral, c.z());
  const double alpha = std::asin(radius_m / d);
  if (theta + alpha >= M_PI / 2 - 1e-6) return Eigen::Vector2d::Zero();
  const auto centre_px = camera.project(c);
  if (!centre_px) return Eigen::Vector2d::Zero();
  // The tangent cone meets the plane z = 1 in an ellipse whose major axis is radial, with ends at
  // tan(theta - alpha) and tan(theta + alpha) from the principal point.
  const double rho = 0.5 * (std::tan(theta + alpha) + std::tan(theta - alpha));
  const Eigen::Vector2d u = lateral > 1e-12 ? Eigen::Vector2d(c.head<2>() / lateral) : Eigen::Vector2d::Zero();
  const auto ellipse_px = camera.project(Eigen::Vector3d(rho * u.x(), rho * u.y(), 1.0));
  if (!ellipse_px) return Eigen::Vector2d::Zero();
  return *ellipse_px - *centre_px;
}

Eigen::Vector2d circle_centroid_offset_px(const camera::PinholeCamera& camera, const Eigen::Vector3d& c,
                                          const Eigen::Vector3d& n, double radius_m) {
  if (!(radius_m > 0) || !(n.norm() > 0)) return Eigen::Vector2d::Zero();
  const Eigen::Vector3d normal = n.normalized();
  // Lowest point of the rim in depth: c.z - r sin(angle between the normal and the optical axis).
  const double sin_rim = std::sqrt(std::max(0.0, 1.0 - normal.z() * normal.z()));
  if (c.z() - radius_m * sin_rim <= 0 || std::abs(normal.dot(c.normalized())) < 1e-9) return Eigen::Vector2d::Zero();
  // The plane's points c + a e1 + b e2 map to normalized image coordinates by the homography
  // H = [e1 e2 c]; the circle a^2 + b^2 = r^2 is the conic Q, its image H^-T Q H^-1, whose centre
  // (gradient's first two components zero) is the ellipse centre.
  const Eigen::Vector3d e1 = normal.unitOrthogonal(), e2 = normal.cross(e1);
  Eigen::Matrix3d H;
  H << e1, e2, c;
  const Eigen::Matrix3d Hinv = H.inverse();
  const Eigen::Matrix3d C = Hinv.transpose() * Eigen::Vector3d(1, 1, -radius_m * radius_m).asDiagonal() * Hinv;
  const Eigen::Matrix2d A = C.topLeftCorner<2, 2>();
  if (!(A.determinant() > 0)) return Eigen::Vector2d::Zero();
  const Eigen::Vector2d centre = A.partialPivLu().solve(Eigen::Vector2d(-C.topRightCorner<2, 1>()));
  const auto ellipse_px = camera.project(Eigen::Vector3d(centre.x(), centre.y(), 1.0));
  const auto centre_px = camera.project(c);
  if (!ellipse_px || !centre_px) return Eigen::Vector2d::Zero();
  return *ellipse_px - *centre_px;
}

}  // namespace mcl::geometry
