#include "multicam_localization/calib/extrinsic.hpp"

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>
#include <numeric>
#include <stdexcept>

namespace mcl::calib {

PnpMethod pnp_method_from_name(const std::string& name) {
  if (name == "auto" || name.empty()) return PnpMethod::kAuto;
  if (name == "sqpnp") return PnpMethod::kSqpnp;
  if (name == "epnp") return PnpMethod::kEpnp;
  if (name == "ippe") return PnpMethod::kIppe;
  if (name == "iterative") return PnpMethod::kIterative;
  throw std::invalid_argument("unknown PnP method '" + name + "': use auto, sqpnp, epnp, ippe or iterative");
}

Eigen::Vector3d PnpResult::camera_centre() const {
  return -T_camera_map.linear().transpose() * T_camera_map.translation();
}

namespace {

struct CvCamera {
  cv::Mat K, D;
};

CvCamera to_cv(const camera::CameraCalibration& calib) {
  if (calib.distortion_model != "plumb_bob" && calib.distortion_model != "rational_polynomial" &&
      calib.distortion_model != "none" && !calib.distortion_model.empty()) {
    throw std::invalid_argument(
        "extrinsic calibration needs a pinhole camera (plumb_bob or rational_polynomial), not '" +
        calib.distortion_model + "'");
  }
  CvCamera c;
  cv::eigen2cv(calib.K, c.K);
  c.D = cv::Mat(calib.D, true).reshape(1, 1);
  if (c.D.empty()) c.D = cv::Mat::zeros(1, 5, CV_64F);
  return c;
}

// 0 = collinear / coincident, 1 = coplanar, 2 = general 3D.
int point_rank(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : p) mean += q;
  mean /= static_cast<double>(p.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& q : p) S += (q - mean) * (q - mean).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(S).singularValues();  // descending
  if (sv[0] <= 0 || sv[1] / sv[0] < 1e-8) return 0;
  if (sv[2] / sv[0] < 1e-10) return 1;
  return 2;
}

}  // namespace

std::vector<double> reprojection_errors(const std::vector<Eigen::Vector3d>& points_map,
                                        const std::vector<Eigen::Vector2d>& pixels,
                                        const camera::CameraCalibration& calib,
                                        const geometry::Transform& T_camera_map) {
  const auto cam = calib.pinhole();
  std::vector<double> errors;
  for (size_t i = 0; i < points_map.size(); ++i) {
    const auto uv = cam.project(T_camera_map * points_map[i]);
    errors.push_back(uv ? (*uv - pixels[i]).norm() : std::numeric_limits<double>::quiet_NaN());
  }
  return errors;
}

namespace {

// Throws std::invalid_argument saying what is wrong with the input; returns point_rank (1 or 2).
int check_pnp_input(const std::vector<Eigen::Vector3d>& points_map, const std::vector<Eigen::Vector2d>& pixels,
                    const camera::CameraCalibration& calib, const std::vector<double>& pixel_sigmas_px) {
  if (!pixel_sigmas_px.empty() && pixel_sigmas_px.size() != points_map.size()) {
    throw std::invalid_argument("PnP: " + std::to_string(pixel_sigmas_px.size()) + " pixel sigmas for " +
                                std::to_string(points_map.size()) + " points");
  }
  for (double s : pixel_sigmas_px) {
    if (!(s > 0.0) || !std::isfinite(s)) throw std::invalid_argument("PnP: pixel sigmas must be positive and finite");
  }
  if (points_map.size() != pixels.size()) {
    throw std::invalid_argument("PnP: " + std::to_string(points_map.size()) + " 3D points but " +
                                std::to_string(pixels.size()) + " image points");
  }
  if (points_map.size() < 4) {
    throw std::invalid_argument("PnP needs at least 4 reference points, got " + std::to_string(points_map.size()) +
                                ": make more reference points visible to this camera");
  }
  for (size_t i = 0; i < points_map.size(); ++i) {
    if (!points_map[i].allFinite() || !pixels[i].allFinite()) {
      throw std::invalid_argument("PnP: point " + std::to_string(i) + " is not finite (NaN/inf): fix the input");
    }
  }
  if (const std::string problem = calib.validate(); !problem.empty()) {
    throw std::invalid_argument("PnP: invalid camera calibration: " + problem);
  }
  const int rank = point_rank(points_map);
  if (rank == 0) {
    throw std::invalid_argument(
        "PnP: the reference points are collinear (degenerate geometry): use points that span"
        " a plane, not a line");
  }
  return rank;
}

// The inlier correspondences PnP solves on.
struct PnpPoints {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
};

// RANSAC's consensus replaces `inliers`; throws when it has fewer than 4 points.
void select_ransac_inliers(const PnpPoints& all, const CvCamera& cam, const PnpOptions& options,
                           std::vector<int>& inliers, cv::Mat& rvec, cv::Mat& tvec) {
  std::vector<int> consensus;
  if (!cv::solvePnPRansac(all.obj, all.img, cam.K, cam.D, rvec, tvec, false, options.ransac_iterations,
                          static_cast<float>(options.ransac_threshold_px), options.ransac_confidence, consensus,
                          cv::SOLVEPNP_EPNP) ||
      consensus.size() < 4) {
    throw std::runtime_error("PnP RANSAC found no consensus of 4 or more points within " +
                             std::to_string(options.ransac_threshold_px) +
                             " px: check the point numbering and the camera intrinsics");
  }
  inliers = consensus;
}

// The OpenCV solver flag for options.method (auto: IPPE for coplanar points, else SQPnP); sets
// result.method to its name.
int pnp_solver_flag(const PnpOptions& options, int rank, PnpResult& result) {
  PnpMethod method = options.method;
  if (method == PnpMethod::kAuto) method = rank == 1 ? PnpMethod::kIppe : PnpMethod::kSqpnp;
  if (method == PnpMethod::kIppe && rank != 1) {
    throw std::invalid_argument("PnP: IPPE needs coplanar points; these are not (use sqpnp or auto)");
  }
  int flag = cv::SOLVEPNP_SQPNP;
  switch (method) {
    case PnpMethod::kEpnp:
      flag = cv::SOLVEPNP_EPNP;
      result.method = "epnp";
      break;
    case PnpMethod::kIppe:
      flag = cv::SOLVEPNP_IPPE;
      result.method = "ippe";
      break;
    case PnpMethod::kIterative:
      flag = cv::SOLVEPNP_ITERATIVE;
      result.method = "iterative";
      break;
    default:
      flag = cv::SOLVEPNP_SQPNP;
      result.method = "sqpnp";
      break;
  }
  if (options.ransac) result.method = "ransac+" + result.method;
  return flag;
}

// solvePnPGeneric returns every candidate (IPPE gives two for planar targets): keeps the best in
// rvec, tvec.
void best_pnp_candidate(const PnpPoints& points, const CvCamera& cam, int flag, cv::Mat& rvec, cv::Mat& tvec) {
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat errs;
  // ITERATIVE alone starts from a DLT that needs many points: start it from EPnP (the seed's
  // ITERATIVE + LM is then the refinement).
  const int start_flag = flag == cv::SOLVEPNP_ITERATIVE ? cv::SOLVEPNP_EPNP : flag;
  const int n = cv::solvePnPGeneric(points.obj, points.img, cam.K, cam.D, rvecs, tvecs, false,
                                    static_cast<cv::SolvePnPMethod>(start_flag), cv::noArray(), cv::noArray(), errs);
  if (n <= 0) throw std::runtime_error("PnP found no pose: check the point numbering and intrinsics");
  int best = 0;
  for (int k = 1; k < n; ++k) {
    if (errs.at<double>(k) < errs.at<double>(best)) best = k;
  }
  rvec = rvecs[best];
  tvec = tvecs[best];
}

// RANSAC (options.ransac) picks the inliers; the chosen OpenCV solver (auto: IPPE for coplanar
// points, else SQPnP) gives the best of its candidates, refined by LM when asked. Sets
// result.method and fills points with the inliers.
void initial_pnp_pose(const PnpPoints& all, const CvCamera& cam, const PnpOptions& options, int rank, PnpResult& result,
                      std::vector<int>& inliers, PnpPoints& points, cv::Mat& rvec, cv::Mat& tvec) {
  if (options.ransac) select_ransac_inliers(all, cam, options, inliers, rvec, tvec);
  for (int i : inliers) {
    points.obj.push_back(all.obj[i]);
    points.img.push_back(all.img[i]);
  }
  const int flag = pnp_solver_flag(options, rank, result);
  best_pnp_candidate(points, cam, flag, rvec, tvec);
  if (flag == cv::SOLVEPNP_ITERATIVE)
    cv::solvePnP(points.obj, points.img, cam.K, cam.D, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  if (options.refine_lm) {
    cv::solvePnPRefineLM(points.obj, points.img, cam.K, cam.D, rvec, tvec,
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-12));
  }
  rvec.convertTo(rvec, CV_64F);
  tvec.convertTo(tvec, CV_64F);
}

// Jacobian of the projection w.r.t. [rvec, tvec] and the residuals (projected - measured).
void linearize_projection(const PnpPoints& points, const CvCamera& cam, const cv::Mat& rv, const cv::Mat& tv,
                          Eigen::MatrixXd& Je, Eigen::VectorXd& res) {
  std::vector<cv::Point2d> projected;
  cv::Mat J;
  cv::projectPoints(points.obj, rv, tv, cam.K, cam.D, projected, J);
  Je.resize(J.rows, 6);
  for (int r = 0; r < J.rows; ++r)
    for (int c = 0; c < 6; ++c) Je(r, c) = J.at<double>(r, c);
  res.resize(J.rows);
  for (size_t i = 0; i < projected.size(); ++i) {
    res[2 * i] = projected[i].x - points.img[i].x;
    res[2 * i + 1] = projected[i].y - points.img[i].y;
  }
}

// Weighted Levenberg-Marquardt from (rvec, tvec), residual weights w; Je and res follow the pose.
void refine_weighted(const PnpPoints& points, const CvCamera& cam, const Eigen::VectorXd& w, cv::Mat& rvec,
                     cv::Mat& tvec, Eigen::MatrixXd& Je, Eigen::VectorXd& res) {
  double cost = res.dot(w.asDiagonal() * res), lambda = 1e-3;
  for (int it = 0; it < 50; ++it) {
    const Eigen::Matrix<double, 6, 6> H = Je.transpose() * w.asDiagonal() * Je;
    const Eigen::Matrix<double, 6, 1> g = Je.transpose() * (w.asDiagonal() * res);
    Eigen::Matrix<double, 6, 6> Hd = H;
    Hd.diagonal() *= 1.0 + lambda;
    const Eigen::Matrix<double, 6, 1> step = -Hd.ldlt().solve(g);
    cv::Mat rv = rvec.clone(), tv = tvec.clone();
    for (int k = 0; k < 3; ++k) {
      rv.at<double>(k) += step[k];
      tv.at<double>(k) += step[k + 3];
    }
    Eigen::MatrixXd Jn;
    Eigen::VectorXd rn;
    linearize_projection(points, cam, rv, tv, Jn, rn);
    const double cn = rn.dot(w.asDiagonal() * rn);
    if (cn < cost) {
      const bool converged = cost - cn < 1e-12 * cost;
      rvec = rv, tvec = tv, Je = Jn, res = rn, cost = cn;
      lambda = std::max(lambda / 10, 1e-9);
      if (converged) break;
    } else {
      lambda *= 10;
      if (lambda > 1e6) break;
    }
  }
}

// The covariance of (C, w), with C = -R(r)^T t the camera centre and w the map-axes rotation of
// R_map_camera = R(r)^T relative to the solution, from that of (r, t): numerical Jacobian.
Eigen::Matrix<double, 6, 6> map_pose_covariance(const Eigen::Vector3d& r, const Eigen::Vector3d& t,
                                                const Eigen::Matrix<double, 6, 6>& covariance) {
  Eigen::Matrix<double, 6, 1> x;
  x << r, t;
  const Eigen::Matrix3d R0t = geometry::rotation_from_rodrigues(r).transpose();
  const auto map_pose = [&](const Eigen::Matrix<double, 6, 1>& xv) -> Eigen::Matrix<double, 6, 1> {
    const Eigen::Matrix3d Rt = geometry::rotation_from_rodrigues(xv.head<3>()).transpose();
    Eigen::Matrix<double, 6, 1> out;
    out.head<3>() = -Rt * xv.tail<3>();
    out.tail<3>() = geometry::rodrigues_from_rotation(Rt * R0t.transpose());
    return out;
  };
  Eigen::Matrix<double, 6, 6> Jm;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> xp = x, xm = x;
    const double h = 1e-7;
    xp[k] += h;
    xm[k] -= h;
    Jm.col(k) = (map_pose(xp) - map_pose(xm)) / (2 * h);
  }
  return Jm * covariance * Jm.transpose();
}

}  // namespace

PnpResult solve_pnp(const std::vector<Eigen::Vector3d>& points_map, const std::vector<Eigen::Vector2d>& pixels,
                    const camera::CameraCalibration& calib, const PnpOptions& options,
                    const std::vector<double>& pixel_sigmas_px) {
  const int rank = check_pnp_input(points_map, pixels, calib, pixel_sigmas_px);
  const CvCamera cam = to_cv(calib);
  PnpPoints all;
  for (size_t i = 0; i < points_map.size(); ++i) {
    all.obj.emplace_back(points_map[i].x(), points_map[i].y(), points_map[i].z());
    all.img.emplace_back(pixels[i].x(), pixels[i].y());
  }

  PnpResult result;
  std::vector<int> inliers(all.obj.size());
  std::iota(inliers.begin(), inliers.end(), 0);
  cv::Mat rvec, tvec;
  try {
    PnpPoints points;
    initial_pnp_pose(all, cam, options, rank, result, inliers, points, rvec, tvec);
    // Per-residual weights 1 / sigma^2 (x and y of each inlier).
    Eigen::VectorXd w = Eigen::VectorXd::Ones(2 * static_cast<Eigen::Index>(points.obj.size()));
    if (!pixel_sigmas_px.empty()) {
      for (size_t k = 0; k < inliers.size(); ++k) {
        w[2 * k] = w[2 * k + 1] = 1.0 / (pixel_sigmas_px[inliers[k]] * pixel_sigmas_px[inliers[k]]);
      }
    }
    Eigen::MatrixXd Je;
    Eigen::VectorXd res;
    linearize_projection(points, cam, rvec, tvec, Je, res);
    if (!pixel_sigmas_px.empty()) refine_weighted(points, cam, w, rvec, tvec, Je, res);
    const double ssr = res.squaredNorm();
    const size_t n_in = points.obj.size();
    result.rms_px = std::sqrt(ssr / n_in);
    const double dof = 2.0 * n_in - 6.0;
    const Eigen::Matrix<double, 6, 6> JtJ = Je.transpose() * w.asDiagonal() * Je;
    Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(JtJ, Eigen::ComputeFullU | Eigen::ComputeFullV);
    if (svd.singularValues()(5) <= svd.singularValues()(0) * 1e-14) {
      throw std::invalid_argument(
          "PnP: the pose is not determined by these points (degenerate geometry): spread the"
          " reference points over the field of view");
    }
    const double sigma2 = dof > 0 ? res.dot(w.asDiagonal() * res) / dof : 0.0;
    result.covariance = sigma2 * JtJ.inverse();
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("PnP failed in OpenCV: ") + e.what());
  }

  Eigen::Vector3d r, t;
  for (int i = 0; i < 3; ++i) {
    r[i] = rvec.at<double>(i);
    t[i] = tvec.at<double>(i);
  }
  if (!r.allFinite() || !t.allFinite()) throw std::runtime_error("PnP returned a non-finite pose");
  result.T_camera_map = geometry::make_transform(geometry::rotation_from_rodrigues(r), t);
  result.inliers = inliers;
  result.residuals_px = reprojection_errors(points_map, pixels, calib, result.T_camera_map);
  result.map_pose_covariance = map_pose_covariance(r, t, result.covariance);
  result.centre_covariance = result.map_pose_covariance.topLeftCorner<3, 3>();
  return result;
}

}  // namespace mcl::calib
