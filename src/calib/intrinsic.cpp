#include "multicam_localization/calib/intrinsic.hpp"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace mcl::calib {

int IntrinsicOptions::opencv_flags() const {
  if (fisheye) {
    int f = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
    if (fix_principal_point) f |= cv::fisheye::CALIB_FIX_PRINCIPAL_POINT;
    return f;
  }
  int f = 0;
  if (fix_aspect_ratio) f |= cv::CALIB_FIX_ASPECT_RATIO;
  if (zero_tangential) f |= cv::CALIB_ZERO_TANGENT_DIST;
  if (fix_principal_point) f |= cv::CALIB_FIX_PRINCIPAL_POINT;
  if (rational_model) f |= cv::CALIB_RATIONAL_MODEL;
  if (fix_k3) f |= cv::CALIB_FIX_K3;
  return f;
}

ViewParams view_params(const std::vector<cv::Point2f>& corners, const BoardSpec& board, cv::Size image_size) {
  if (static_cast<int>(corners.size()) != board.corner_count()) {
    throw std::invalid_argument("view has " + std::to_string(corners.size()) + " corners, the " +
                                std::to_string(board.cols) + "x" + std::to_string(board.rows) + " board has " +
                                std::to_string(board.corner_count()));
  }
  const auto v = [](const cv::Point2f& p) { return cv::Vec2d(p.x, p.y); };
  const cv::Vec2d up_left = v(corners[0]);
  const cv::Vec2d up_right = v(corners[board.cols - 1]);
  const cv::Vec2d down_right = v(corners.back());
  const cv::Vec2d down_left = v(corners[corners.size() - board.cols]);
  // Quadrilateral area from its diagonals.
  const cv::Vec2d a = up_right - up_left, b = down_right - up_right, c = down_left - down_right;
  const cv::Vec2d p = b + c, q = a + b;
  const double area = std::abs(p[0] * q[1] - p[1] * q[0]) / 2.0;
  const double border = std::sqrt(area);
  double mean_x = 0, mean_y = 0;
  for (const auto& pt : corners) {
    mean_x += pt.x;
    mean_y += pt.y;
  }
  mean_x /= corners.size();
  mean_y /= corners.size();
  const double w = image_size.width, h = image_size.height;
  ViewParams out;
  out.x = std::clamp((mean_x - border / 2) / std::max(1.0, w - border), 0.0, 1.0);
  out.y = std::clamp((mean_y - border / 2) / std::max(1.0, h - border), 0.0, 1.0);
  out.size = std::sqrt(area / (w * h));
  const cv::Vec2d ab = up_left - up_right, cb = down_right - up_right;
  const double denom = cv::norm(ab) * cv::norm(cb);
  const double angle = denom > 0 ? std::acos(std::clamp(ab.dot(cb) / denom, -1.0, 1.0)) : M_PI / 2;
  out.skew = std::min(1.0, 2.0 * std::abs(M_PI / 2 - angle));
  return out;
}

Coverage coverage_of(const std::vector<ViewParams>& views) {
  Coverage c;
  if (views.empty()) return c;
  double lo_x = 1, hi_x = 0, lo_y = 1, hi_y = 0, hi_size = 0, hi_skew = 0;
  for (const auto& v : views) {
    lo_x = std::min(lo_x, v.x);
    hi_x = std::max(hi_x, v.x);
    lo_y = std::min(lo_y, v.y);
    hi_y = std::max(hi_y, v.y);
    hi_size = std::max(hi_size, v.size);
    hi_skew = std::max(hi_skew, v.skew);
  }
  c.x = std::min(1.0, (hi_x - lo_x) / 0.7);
  c.y = std::min(1.0, (hi_y - lo_y) / 0.7);
  c.size = std::min(1.0, hi_size / 0.4);
  c.skew = std::min(1.0, hi_skew / 0.5);
  return c;
}

bool adds_coverage(const ViewParams& candidate, const std::vector<ViewParams>& stored, double min_distance) {
  for (const auto& s : stored) {
    const double d = std::abs(candidate.x - s.x) + std::abs(candidate.y - s.y) + std::abs(candidate.size - s.size) +
                     std::abs(candidate.skew - s.skew);
    if (d <= min_distance) return false;
  }
  return true;
}

FocalCheck check_focal_length(double fx_px, int image_width_px, double focal_length_mm, double sensor_width_mm,
                              double tolerance_fraction) {
  FocalCheck check;
  if (!(focal_length_mm > 0) || !(sensor_width_mm > 0)) return check;
  check.checked = true;
  check.expected_fx_px = image_width_px * focal_length_mm / sensor_width_mm;
  check.deviation_px = fx_px - check.expected_fx_px;
  const double tolerance_px = tolerance_fraction * check.expected_fx_px;
  check.ok = std::abs(check.deviation_px) <= tolerance_px;
  std::ostringstream msg;
  msg.precision(1);
  msg << std::fixed << "fx = " << fx_px << " px, expected " << check.expected_fx_px << " px from " << image_width_px
      << " px * " << focal_length_mm << " mm / " << sensor_width_mm << " mm sensor width (off by " << check.deviation_px
      << " px, tolerance " << tolerance_px << " px)";
  if (!check.ok) {
    msg << ": check the lens focal length and sensor width, or collect views that cover more of the image and"
           " tilt the board more";
  }
  check.message = msg.str();
  return check;
}

namespace {

struct Pass {
  cv::Mat K, D;
  double rms = 0;
  std::vector<cv::Vec3d> rvecs, tvecs;
  std::vector<double> per_view;
  std::vector<double> std_dev;
};

Pass run_pass(const std::vector<std::vector<cv::Point3f>>& object, const std::vector<std::vector<cv::Point2f>>& image,
              cv::Size size, const IntrinsicOptions& opt) {
  Pass pass;
  const int flags = opt.opencv_flags();
  if (opt.fisheye) {
    // cv::fisheye wants CV_64FC3 / CV_64FC2 point vectors.
    std::vector<std::vector<cv::Vec3d>> obj(object.size());
    std::vector<std::vector<cv::Vec2d>> img(image.size());
    for (size_t i = 0; i < object.size(); ++i) {
      for (const auto& p : object[i]) obj[i].emplace_back(p.x, p.y, p.z);
      for (const auto& p : image[i]) img[i].emplace_back(p.x, p.y);
    }
    pass.K = cv::Mat::eye(3, 3, CV_64F);
    pass.D = cv::Mat::zeros(4, 1, CV_64F);
    std::vector<cv::Mat> rv, tv;
    pass.rms = cv::fisheye::calibrate(obj, img, size, pass.K, pass.D, rv, tv, flags,
                                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
    for (size_t i = 0; i < rv.size(); ++i) {
      pass.rvecs.emplace_back(rv[i].reshape(1, 3));
      pass.tvecs.emplace_back(tv[i].reshape(1, 3));
      std::vector<cv::Vec2d> projected;
      cv::fisheye::projectPoints(obj[i], projected, pass.rvecs[i], pass.tvecs[i], pass.K, pass.D);
      double sq = 0;
      for (size_t j = 0; j < projected.size(); ++j) sq += cv::norm(projected[j] - img[i][j], cv::NORM_L2SQR);
      pass.per_view.push_back(std::sqrt(sq / projected.size()));
    }
    return pass;
  }
  pass.K = cv::Mat::eye(3, 3, CV_64F);
  if (opt.fix_aspect_ratio) pass.K.at<double>(0, 0) = opt.aspect_ratio;
  pass.D = cv::Mat::zeros(opt.rational_model ? 8 : 5, 1, CV_64F);
  std::vector<cv::Mat> rv, tv;
  cv::Mat std_intr, std_extr, per_view;
  pass.rms = cv::calibrateCamera(object, image, size, pass.K, pass.D, rv, tv, std_intr, std_extr, per_view, flags);
  for (size_t i = 0; i < rv.size(); ++i) {
    pass.rvecs.emplace_back(rv[i].reshape(1, 3));
    pass.tvecs.emplace_back(tv[i].reshape(1, 3));
  }
  per_view.reshape(1, 1).convertTo(per_view, CV_64F);
  pass.per_view.assign(per_view.begin<double>(), per_view.end<double>());
  const int n_intr = 4 + pass.D.rows;
  for (int i = 0; i < std::min(n_intr, std_intr.rows); ++i) pass.std_dev.push_back(std_intr.at<double>(i));
  return pass;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The views' checks: enough of them, each with every corner of the board, all finite. Returns the
// minimum view count; throws std::invalid_argument saying what to do.
int checked_view_count(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size, const BoardSpec& board,
                       const IntrinsicOptions& options) {
  board.check();
  if (image_size.width <= 0 || image_size.height <= 0) throw std::invalid_argument("image size must be positive");
  const int min_views = std::max(options.min_views, options.fisheye ? 3 : 2);
  if (static_cast<int>(views.size()) < min_views) {
    throw std::invalid_argument("only " + std::to_string(views.size()) + " board views; collect at least " +
                                std::to_string(min_views) + " (10-20 recommended) covering the whole image");
  }
  if (options.fix_aspect_ratio && !(options.aspect_ratio > 0)) throw std::invalid_argument("aspect_ratio must be > 0");
  for (size_t i = 0; i < views.size(); ++i) {
    if (static_cast<int>(views[i].size()) != board.corner_count()) {
      throw std::invalid_argument("view " + std::to_string(i) + " has " + std::to_string(views[i].size()) +
                                  " corners but the board has " + std::to_string(board.corner_count()) +
                                  ": check --board (inner corners, COLSxROWS)");
    }
    for (const auto& p : views[i]) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
        throw std::invalid_argument("view " + std::to_string(i) + " has a non-finite corner");
      }
    }
  }
  return min_views;
}

// calibrateCamera over the views, then again without the views far above the median RMS (at most
// max_rejection_rounds times, never below min_views). Fills the result's view bookkeeping.
Pass calibrate_with_rejection(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size,
                              const BoardSpec& board, const IntrinsicOptions& options, int min_views,
                              IntrinsicResult& result) {
  const auto object_one = board_object_points(board);
  std::vector<int> used(views.size());
  std::iota(used.begin(), used.end(), 0);
  Pass pass;
  for (int round = 0;; ++round) {
    std::vector<std::vector<cv::Point3f>> object(used.size(), object_one);
    std::vector<std::vector<cv::Point2f>> image;
    for (int i : used) image.push_back(views[i]);
    try {
      pass = run_pass(object, image, image_size, options);
    } catch (const cv::Exception& e) {
      throw std::runtime_error(std::string("calibration failed in OpenCV (") + e.what() +
                               "): collect views with the board tilted in different directions");
    }
    if (round == 0) result.initial_per_view_rms_px = pass.per_view;
    if (options.outlier_factor <= 0 || round >= options.max_rejection_rounds) break;
    const double limit = std::max(options.outlier_factor * median(pass.per_view), options.outlier_min_rms_px);
    std::vector<int> keep;
    for (size_t k = 0; k < used.size(); ++k) {
      if (pass.per_view[k] <= limit) keep.push_back(used[k]);
    }
    if (keep.size() == used.size() || static_cast<int>(keep.size()) < min_views) break;
    for (size_t k = 0; k < used.size(); ++k) {
      if (pass.per_view[k] > limit) result.rejected_views.push_back(used[k]);
    }
    used = keep;
  }
  std::sort(result.rejected_views.begin(), result.rejected_views.end());
  result.used_views = used;
  return pass;
}

// The coverage, focal-length and outlier warnings of a result.
void add_warnings(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size, const BoardSpec& board,
                  const IntrinsicOptions& options, IntrinsicResult& result) {
  std::vector<ViewParams> params;
  for (int i : result.used_views) params.push_back(view_params(views[i], board, image_size));
  result.coverage = coverage_of(params);
  if (!result.coverage.good_enough()) {
    std::ostringstream w;
    w.precision(2);
    w << "coverage below camera_calibration's target (x " << result.coverage.x << ", y " << result.coverage.y
      << ", size " << result.coverage.size << ", skew " << result.coverage.skew
      << "; 1.0 = enough): add views near the image edges, closer, and tilted";
    result.warnings.push_back(w.str());
  }
  const auto& c = result.calibration;
  result.focal_check = check_focal_length(c.K(0, 0), c.width, options.focal_length_mm, options.sensor_width_mm,
                                          options.focal_tolerance_fraction);
  if (result.focal_check.checked && !result.focal_check.ok) result.warnings.push_back(result.focal_check.message);
  if (!result.rejected_views.empty()) {
    result.warnings.push_back(std::to_string(result.rejected_views.size()) +
                              " view(s) rejected as outliers (blurred or mis-detected boards)");
  }
}

}  // namespace

IntrinsicResult calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size,
                                     const BoardSpec& board, const IntrinsicOptions& options,
                                     const std::string& camera_name) {
  const int min_views = checked_view_count(views, image_size, board, options);
  IntrinsicResult result;
  result.flags = options.opencv_flags();
  const Pass pass = calibrate_with_rejection(views, image_size, board, options, min_views, result);
  if (!std::isfinite(pass.rms) || !cv::checkRange(pass.K) || !cv::checkRange(pass.D)) {
    throw std::runtime_error(
        "calibration returned non-finite values: the views are degenerate (all boards parallel?);"
        " tilt the board and cover the image");
  }
  result.rms_px = pass.rms;
  result.per_view_rms_px = pass.per_view;
  result.rvecs = pass.rvecs;
  result.tvecs = pass.tvecs;
  result.std_dev_intrinsics = pass.std_dev;

  auto& c = result.calibration;
  c.camera_name = camera_name;
  c.width = image_size.width;
  c.height = image_size.height;
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) c.K(r, col) = pass.K.at<double>(r, col);
  c.D.assign(pass.D.begin<double>(), pass.D.end<double>());
  // calibrateCamera may hand back 14 coefficients; ROS models carry 5 (plumb_bob) or 8 (rational).
  if (!options.fisheye) c.D.resize(options.rational_model ? 8 : 5, 0.0);
  c.distortion_model = options.fisheye ? "equidistant" : (options.rational_model ? "rational_polynomial" : "plumb_bob");
  c.R.setIdentity();
  c.set_monocular_projection();
  add_warnings(views, image_size, board, options, result);
  return result;
}

}  // namespace mcl::calib
