#include "multicam_localization/calib/reference_frame.hpp"

#include <ceres/ceres.h>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>

namespace mcl::calib {

namespace {

struct DistanceResidual {
  DistanceResidual(double d) : d_(d) {}
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    const T dx = a[0] - b[0], dy = a[1] - b[1];
    r[0] = T(d_) - ceres::sqrt(dx * dx + dy * dy + T(1e-18));
    return true;
  }
  double d_;
};

// Rotates/reflects 2D points so that p[0] = 0, p[1] on +x, p[k] (first off the x axis) on +y.
void align_2d(std::vector<Eigen::Vector2d>& p, double scale) {
  const Eigen::Vector2d o = p[0];
  for (auto& q : p) q -= o;
  const double ang = std::atan2(p[1].y(), p[1].x());
  const Eigen::Rotation2Dd rot(-ang);
  for (auto& q : p) q = rot * q;
  for (size_t k = 2; k < p.size(); ++k) {
    if (std::abs(p[k].y()) > 1e-6 * scale) {
      if (p[k].y() < 0) {
        for (auto& q : p) q.y() = -q.y();
      }
      return;
    }
  }
  throw std::invalid_argument(
      "reference points are collinear (degenerate geometry): place at least one point off"
      " the line through points 1 and 2");
}

double height_m(const std::vector<double>& heights_m, int i) { return heights_m.empty() ? 0.0 : heights_m[i]; }

void check_distance_matrix_shape(const Eigen::MatrixXd& distances_m, const std::vector<double>& heights_m) {
  const int n = static_cast<int>(distances_m.rows());
  if (n < 3 || distances_m.cols() != n) {
    throw std::invalid_argument("distance matrix must be square with at least 3 points, got " +
                                std::to_string(distances_m.rows()) + "x" + std::to_string(distances_m.cols()));
  }
  if (!heights_m.empty() && static_cast<int>(heights_m.size()) != n) {
    throw std::invalid_argument("got " + std::to_string(heights_m.size()) + " heights for " + std::to_string(n) +
                                " points: give one height per point or none");
  }
}

// The measured distances projected on the floor, squared, after checking each entry; scale_m is
// the largest distance (the collinearity test's length scale).
struct HorizontalDistances {
  Eigen::MatrixXd squared_m2;
  double scale_m = 0;
};

HorizontalDistances horizontal_distances(const Eigen::MatrixXd& distances_m, const std::vector<double>& heights_m) {
  const int n = static_cast<int>(distances_m.rows());
  HorizontalDistances h;
  h.squared_m2.resize(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double d = distances_m(i, j);
      if (!std::isfinite(d) || d < 0) {
        throw std::invalid_argument("distance (" + std::to_string(i + 1) + ", " + std::to_string(j + 1) +
                                    ") is not a finite non-negative number: measure every pair");
      }
      if (std::abs(d - distances_m(j, i)) > 1e-3 + 0.01 * d) {
        throw std::invalid_argument("distance matrix is not symmetric at (" + std::to_string(i + 1) + ", " +
                                    std::to_string(j + 1) + "): check the entries");
      }
      if (i == j && d != 0) throw std::invalid_argument("distance matrix diagonal must be 0");
      if (i != j && d == 0) {
        throw std::invalid_argument("points " + std::to_string(i + 1) + " and " + std::to_string(j + 1) +
                                    " coincide (distance 0)");
      }
      const double dz = height_m(heights_m, i) - height_m(heights_m, j);
      const double davg = 0.5 * (d + distances_m(j, i));
      h.squared_m2(i, j) = std::max(0.0, davg * davg - dz * dz);
      h.scale_m = std::max(h.scale_m, d);
    }
  }
  return h;
}

// Classical MDS: B = -1/2 J H2 J, coordinates from the two largest eigenpairs.
std::vector<Eigen::Vector2d> classical_mds_2d(const Eigen::MatrixXd& H2) {
  const int n = static_cast<int>(H2.rows());
  const Eigen::MatrixXd J = Eigen::MatrixXd::Identity(n, n) - Eigen::MatrixXd::Constant(n, n, 1.0 / n);
  const Eigen::MatrixXd B = -0.5 * J * H2 * J;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(B);
  const Eigen::VectorXd& ev = eig.eigenvalues();  // ascending
  std::vector<Eigen::Vector2d> p(n);
  for (int i = 0; i < n; ++i) {
    p[i] = Eigen::Vector2d(eig.eigenvectors()(i, n - 1) * std::sqrt(std::max(0.0, ev[n - 1])),
                           eig.eigenvectors()(i, n - 2) * std::sqrt(std::max(0.0, ev[n - 2])));
  }
  return p;
}

// Least-squares refinement of the horizontal distances (MDS is exact only for exact data).
void refine_horizontal_distances(const Eigen::MatrixXd& H2, std::vector<Eigen::Vector2d>& p) {
  const int n = static_cast<int>(p.size());
  ceres::Problem problem;
  for (int i = 0; i < n; ++i) problem.AddParameterBlock(p[i].data(), 2);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<DistanceResidual, 1, 2, 2>(new DistanceResidual(std::sqrt(H2(i, j)))),
          nullptr, p[i].data(), p[j].data());
    }
  }
  problem.SetParameterBlockConstant(p[0].data());  // gauge: point 1 at the origin
  ceres::Solver::Options opt;
  opt.max_num_iterations = 100;
  opt.function_tolerance = 1e-14;
  opt.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
}

// The 3D points and how well they reproduce every measured distance.
ReferenceFrameFit fit_from_floor_points(const Eigen::MatrixXd& distances_m, const std::vector<double>& heights_m,
                                        const std::vector<Eigen::Vector2d>& p) {
  const int n = static_cast<int>(p.size());
  ReferenceFrameFit fit;
  double sq = 0;
  for (int i = 0; i < n; ++i) fit.points.emplace_back(p[i].x(), p[i].y(), height_m(heights_m, i));
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double r = distances_m(i, j) - (fit.points[i] - fit.points[j]).norm();
      fit.pair_residuals_m.push_back(r);
      sq += r * r;
      fit.max_residual_m = std::max(fit.max_residual_m, std::abs(r));
    }
  }
  fit.rms_residual_m = std::sqrt(sq / fit.pair_residuals_m.size());
  return fit;
}

}  // namespace

ReferenceFrameFit points_from_distance_matrix(const Eigen::MatrixXd& distances_m,
                                              const std::vector<double>& heights_m) {
  check_distance_matrix_shape(distances_m, heights_m);
  const HorizontalDistances h = horizontal_distances(distances_m, heights_m);
  std::vector<Eigen::Vector2d> p = classical_mds_2d(h.squared_m2);
  align_2d(p, h.scale_m);
  if (p.size() > 3) {
    refine_horizontal_distances(h.squared_m2, p);
    align_2d(p, h.scale_m);
  }
  return fit_from_floor_points(distances_m, heights_m, p);
}

geometry::Transform frame_from_three_points(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                                            const Eigen::Vector3d& p3) {
  const Eigen::Vector3d a = p2 - p1, b = p3 - p1;
  const Eigen::Vector3d n = a.cross(b);
  if (a.norm() < 1e-9 || n.norm() < 1e-9 * a.norm() * std::max(1e-9, b.norm())) {
    throw std::invalid_argument("reference points 1, 2, 3 are coincident or collinear: they cannot define the frame");
  }
  Eigen::Matrix3d R;
  R.row(0) = a.normalized();
  R.row(2) = n.normalized();
  R.row(1) = R.row(2).cross(R.row(0));
  return geometry::make_transform(R, -R * p1);
}

std::vector<Eigen::Vector3d> floor_board_points_map(const FloorBoard& fb, const Eigen::Vector3d& p1,
                                                    const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  fb.board.check();
  const Eigen::Vector3d u = (p2 - p1).normalized();
  Eigen::Vector3d v = (p3 - p1) - (p3 - p1).dot(u) * u;
  if (!u.allFinite() || v.norm() < 1e-9) {
    throw std::invalid_argument("board reference points 1, 2, 3 are collinear: put them on three board corners");
  }
  v.normalize();
  const double s = fb.board.square_size_m;
  const Eigen::Vector3d origin = p1 + fb.first_corner_offset_m.x() * u + fb.first_corner_offset_m.y() * v;
  std::vector<Eigen::Vector3d> out;
  for (int r = 0; r < fb.board.rows; ++r)
    for (int c = 0; c < fb.board.cols; ++c) out.push_back(origin + c * s * u + r * s * v);
  return out;
}

std::vector<cv::Point2f> number_board_corners(const std::vector<cv::Point2f>& detected, int dc, int dr,
                                              const BoardSpec& board, const cv::Point2f& px1, const cv::Point2f& px2,
                                              const cv::Point2f& px3) {
  if (dc < 2 || dr < 2 || static_cast<int>(detected.size()) != dc * dr) {
    throw std::invalid_argument("detected corner grid " + std::to_string(dc) + "x" + std::to_string(dr) +
                                " does not hold " + std::to_string(detected.size()) + " corners");
  }
  const auto at = [&](int r, int c) { return detected[r * dc + c]; };
  const int rs[4] = {0, 0, dr - 1, dr - 1}, cs[4] = {0, dc - 1, 0, dc - 1};
  int best = 0;
  for (int k = 1; k < 4; ++k) {
    if (cv::norm(at(rs[k], cs[k]) - px1) < cv::norm(at(rs[best], cs[best]) - px1)) best = k;
  }
  const int r0 = rs[best], c0 = cs[best];
  const int r1 = r0 == 0 ? dr - 1 : 0, c1 = c0 == 0 ? dc - 1 : 0;
  const auto unit = [](cv::Point2f v) { return v * (1.0f / std::max(1e-6f, static_cast<float>(cv::norm(v)))); };
  const cv::Point2f start = at(r0, c0);
  const cv::Point2f along_cols = unit(at(r0, c1) - start), along_rows = unit(at(r1, c0) - start);
  const cv::Point2f to2 = unit(px2 - start), to3 = unit(px3 - start);
  // The grid axis that points more toward point 2 becomes the first axis.
  const bool cols_first = along_cols.dot(to2) >= along_rows.dot(to2);
  const cv::Point2f first = cols_first ? along_cols : along_rows, second = cols_first ? along_rows : along_cols;
  if (first.dot(to2) < 0.5 || second.dot(to3) < 0.3) {
    throw std::invalid_argument(
        "the board reference points do not match the detected board's corners (point 2 must"
        " lie along one board edge from point 1, point 3 along the other): check the point"
        " numbering");
  }
  const int n_first = cols_first ? dc : dr, n_second = cols_first ? dr : dc;
  if (n_first != board.cols || n_second != board.rows) {
    throw std::invalid_argument("the detected board has " + std::to_string(n_first) + " corners toward point 2 and " +
                                std::to_string(n_second) + " toward point 3, but the board is configured as " +
                                std::to_string(board.cols) + "x" + std::to_string(board.rows) +
                                ": fix the board size or the reference point numbering");
  }
  std::vector<cv::Point2f> out;
  out.reserve(detected.size());
  for (int i = 0; i < n_second; ++i) {
    for (int j = 0; j < n_first; ++j) {
      const int a = cols_first ? i : j, b = cols_first ? j : i;  // a: steps along rows, b: along cols
      const int r = r0 == 0 ? a : dr - 1 - a;
      const int c = c0 == 0 ? b : dc - 1 - b;
      out.push_back(at(r, c));
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> tag_corners_map(const TagPose& tag) {
  if (!(tag.size_m > 0)) throw std::invalid_argument("tag " + std::to_string(tag.id) + " needs a positive size_m");
  const double h = tag.size_m / 2;
  const Eigen::Vector3d local[4] = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : local) out.push_back(tag.T_map_tag * p);
  return out;
}

}  // namespace mcl::calib
