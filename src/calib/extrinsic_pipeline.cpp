#include "multicam_localization/calib/extrinsic_pipeline.hpp"

#include "multicam_localization/detect/checkerboard_detector.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mcl::calib {

detect::BlobDetectorParams default_reference_blob_params() {
  detect::BlobDetectorParams p;
  p.classes = {detect::ColourClass{0, "reference", 5, 22, 120, 255, 90, 255}};
  // Discs on the floor seen from a camera 2-3 m up are ellipses of 2:1 to 4:1: the detector's
  // circle test (0.75) would drop them. Spurious blobs are handled by the numbering instead.
  p.circularity_min = 0.3;
  return p;
}

detect::AprilTagParams default_tag_params() {
  detect::AprilTagParams p;
  p.decimate = 1.0;
  return p;
}

const std::vector<std::string>& extrinsic_methods() {
  static const std::vector<std::string> methods{"points", "board", "tags", "all"};
  return methods;
}

namespace {

struct Blobs {
  std::vector<Eigen::Vector2d> px;
  std::vector<double> sigma_px;
};

Blobs find_blobs(const cv::Mat& bgr, const ExtrinsicInputs& in) {
  const auto set = detect::BlobDetector(in.blobs).detect(bgr);
  Blobs b;
  for (const auto& o : set.observations) {
    b.px.push_back(o.pixel);
    b.sigma_px.push_back(std::max(in.min_blob_sigma_px, std::sqrt(std::max(0.0, o.covariance_px2.trace()) / 2.0)));
  }
  return b;
}

void add(CameraSolution& out, const Eigen::Vector3d& p, const Eigen::Vector2d& px, double sigma) {
  out.points_map.push_back(p);
  out.pixels.push_back(px);
  out.sigmas_px.push_back(sigma);
}

// The board's corners at full resolution with the sector-based detector: a floor board seen from
// a corner of the room is foreshortened 2-3x and strongly in perspective, where the classic
// detector (on a downscaled copy or not) fails on every sim camera.
// `roi` (empty = the whole image) limits the search, which at full resolution takes ~1-2 s.
std::optional<std::vector<cv::Point2f>> find_floor_board(const cv::Mat& bgr, const BoardSpec& board,
                                                         cv::Rect roi = {}) {
  roi = roi.area() > 0 ? (roi & cv::Rect(0, 0, bgr.cols, bgr.rows)) : cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (roi.area() == 0) return std::nullopt;
  detect::CheckerboardParams params;
  params.cols = board.cols;
  params.rows = board.rows;
  params.use_sb = true;
  params.detect_max_width_px = 0;
  const auto set = detect::CheckerboardDetector(params).detect(bgr(roi));
  if (static_cast<int>(set.observations.size()) != board.corner_count()) return std::nullopt;
  std::vector<cv::Point2f> corners;
  for (const auto& o : set.observations) {
    corners.emplace_back(static_cast<float>(o.pixel.x() + roi.x), static_cast<float>(o.pixel.y() + roi.y));
  }
  return corners;
}

std::string board_name(const BoardSpec& b) { return std::to_string(b.cols) + "x" + std::to_string(b.rows); }

// Tag corners of the configured tags the image shows.
void add_tags(const cv::Mat& bgr, const ExtrinsicInputs& in, CameraSolution& out) {
  const auto set = detect::AprilTagDetector(in.tags).detect(bgr);
  for (const auto& o : set.observations) {
    const auto it = std::find_if(in.reference.tags.begin(), in.reference.tags.end(),
                                 [&](const TagPose& t) { return t.id == o.label; });
    if (it == in.reference.tags.end() || o.corners.size() != 4) continue;
    const auto corners_map = tag_corners_map(*it);
    for (int k = 0; k < 4; ++k) add(out, corners_map[k], o.corners[k], in.tag_corner_sigma_px);
    out.tag_ids.push_back(o.label);
    out.tag_corners_used += 4;
  }
}

CameraSolution solve_points(const cv::Mat& bgr, const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  CameraSolution out;
  const auto blobs = find_blobs(bgr, in);
  out.blobs_detected = static_cast<int>(blobs.px.size());
  const auto assoc = associate_reference_points(in.reference.points_map, blobs.px, calib, in.max_numbering_rms_px);
  for (size_t i = 0; i < assoc.blob_of_point.size(); ++i) {
    add(out, in.reference.points_map[i], blobs.px[assoc.blob_of_point[i]], blobs.sigma_px[assoc.blob_of_point[i]]);
  }
  out.reference_points_used = static_cast<int>(out.points_map.size());
  out.pose = solve_pnp(out.points_map, out.pixels, calib, in.pnp);
  return out;
}

// How far (RMS, px) `pose` puts reference points 1, 2, 3 from their nearest blobs.
double rms_to_nearest_blobs_px(const camera::PinholeCamera& cam, const PnpResult& pose,
                               const std::vector<Eigen::Vector3d>& p123, const std::vector<Eigen::Vector2d>& blobs) {
  double ss = 0;
  for (const auto& p : p123) {
    const auto uv = cam.project(pose.T_camera_map * p);
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& b : blobs) {
      if (uv) nearest = std::min(nearest, (b - *uv).norm());
    }
    ss += nearest * nearest;
  }
  return std::sqrt(ss / 3.0);
}

// The best of the grid's numberings (its pixels and pose), and the runner-up's RMS to tell an
// ambiguous board.
struct BoardNumbering {
  double best_rms_px = std::numeric_limits<double>::infinity();
  double second_rms_px = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector2d> pixels;
  PnpResult pose;
};

// Each symmetry of the detected grid numbers the board differently, and each gives an equally
// good board-only PnP (the board rotated 180 degrees is seen from the opposite side of the room):
// the right one is the one whose pose puts points 1, 2, 3 on blobs.
BoardNumbering number_board_by_blobs(const std::vector<cv::Point2f>& corners, const BoardSpec& board,
                                     const std::vector<Eigen::Vector3d>& map_points,
                                     const std::vector<Eigen::Vector3d>& p123,
                                     const std::vector<Eigen::Vector2d>& blobs, const camera::CameraCalibration& calib,
                                     const PnpOptions& pnp) {
  BoardNumbering n;
  const auto cam = calib.pinhole();
  for (const auto& px : board_grid_symmetries(corners, board.cols, board.rows, board)) {
    PnpResult pose;
    try {
      pose = solve_pnp(map_points, px, calib, pnp);
    } catch (const std::exception&) {
      continue;
    }
    const double rms = rms_to_nearest_blobs_px(cam, pose, p123, blobs);
    if (rms < n.best_rms_px) {
      n.second_rms_px = n.best_rms_px, n.best_rms_px = rms, n.pixels = px, n.pose = pose;
    } else {
      n.second_rms_px = std::min(n.second_rms_px, rms);
    }
  }
  return n;
}

CameraSolution solve_board(const cv::Mat& bgr, const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  if (!in.reference.has_board) {
    throw std::invalid_argument("method board needs a 'board' section in the reference points file");
  }
  CameraSolution out;
  const auto& fb = in.reference.board;
  const auto corners = find_floor_board(bgr, fb.board);
  if (!corners) {
    throw std::runtime_error("no " + board_name(fb.board) +
                             " board found: check the board size (inner corners) and that it is fully visible");
  }
  const auto blobs = find_blobs(bgr, in).px;
  out.blobs_detected = static_cast<int>(blobs.size());
  if (blobs.size() < 3) {
    throw std::runtime_error("found " + std::to_string(blobs.size()) +
                             " reference blobs; the board needs points 1, 2, 3 visible to be numbered");
  }
  const auto map_points =
      floor_board_points_map(fb, in.reference.point(1), in.reference.point(2), in.reference.point(3));
  const std::vector<Eigen::Vector3d> p123{in.reference.point(1), in.reference.point(2), in.reference.point(3)};
  const BoardNumbering numbering = number_board_by_blobs(*corners, fb.board, map_points, p123, blobs, calib, in.pnp);
  if (numbering.pixels.empty() || !(numbering.best_rms_px <= in.max_numbering_rms_px)) {
    throw std::runtime_error("no numbering of the board puts reference points 1, 2, 3 on blobs (best " +
                             std::to_string(numbering.best_rms_px) +
                             " px): check the board section (size, first_corner_offset_m)"
                             " and that points 1, 2, 3 are visible");
  }
  if (!(numbering.second_rms_px > 2.0 * numbering.best_rms_px)) {
    throw std::runtime_error(
        "the board's numbering is ambiguous (two orientations put points 1, 2, 3 on blobs):"
        " place the points so they are not symmetric about the board");
  }
  out.pose = numbering.pose;
  for (size_t i = 0; i < map_points.size(); ++i) add(out, map_points[i], numbering.pixels[i], in.board_corner_sigma_px);
  out.board_corners_used = static_cast<int>(map_points.size());
  return out;
}

CameraSolution solve_tags(const cv::Mat& bgr, const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  if (in.reference.tags.empty()) {
    throw std::invalid_argument(
        "method tags needs a 'tags' section (id, size_m, position, rpy) in the reference points"
        " file or a tags file");
  }
  CameraSolution out;
  add_tags(bgr, in, out);
  if (out.tag_corners_used == 0) {
    throw std::runtime_error("none of the " + std::to_string(in.reference.tags.size()) + " configured " +
                             in.tags.family + " tags is visible: check the tag family, ids and lighting");
  }
  out.pose = solve_pnp(out.points_map, out.pixels, calib, in.pnp);
  return out;
}

// The first pose (from the tags) numbers every visible blob: each reference point takes the
// nearest blob to where the pose projects it.
void add_points_by_pose(const Blobs& blobs, const camera::CameraCalibration& calib, const ExtrinsicInputs& in,
                        const geometry::Transform& T_camera_map, CameraSolution& out) {
  const auto cam = calib.pinhole();
  const double gate_px = 2.0 * in.max_numbering_rms_px;
  std::vector<int> blob_of_point(in.reference.points_map.size(), -1);
  for (size_t i = 0; i < in.reference.points_map.size(); ++i) {
    const auto uv = cam.project(T_camera_map * in.reference.points_map[i]);
    if (!uv) continue;
    double best = gate_px;
    for (size_t b = 0; b < blobs.px.size(); ++b) {
      const double d = (blobs.px[b] - *uv).norm();
      if (d < best) best = d, blob_of_point[i] = static_cast<int>(b);
    }
  }
  for (size_t i = 0; i < blob_of_point.size(); ++i) {
    if (blob_of_point[i] < 0) continue;
    // A blob claimed by two points is ambiguous: use neither.
    if (std::count(blob_of_point.begin(), blob_of_point.end(), blob_of_point[i]) > 1) continue;
    add(out, in.reference.points_map[i], blobs.px[blob_of_point[i]], blobs.sigma_px[blob_of_point[i]]);
    ++out.reference_points_used;
  }
}

// Without tags every reference point must be seen, numbered by PnP consistency; returns the pose
// that numbered them.
geometry::Transform add_points_by_association(const Blobs& blobs, const camera::CameraCalibration& calib,
                                              const ExtrinsicInputs& in, CameraSolution& out) {
  const auto assoc = associate_reference_points(in.reference.points_map, blobs.px, calib, in.max_numbering_rms_px);
  for (size_t i = 0; i < assoc.blob_of_point.size(); ++i) {
    add(out, in.reference.points_map[i], blobs.px[assoc.blob_of_point[i]], blobs.sigma_px[assoc.blob_of_point[i]]);
  }
  out.reference_points_used = static_cast<int>(assoc.blob_of_point.size());
  return assoc.pose.T_camera_map;
}

// Search where the first pose puts the board (its outer squares and margin included); empty (the
// whole image) when part of the board does not project.
cv::Rect predicted_board_roi(const std::vector<Eigen::Vector3d>& map_points, const BoardSpec& board,
                             const camera::CameraCalibration& calib, const geometry::Transform& T_camera_map) {
  const auto cam = calib.pinhole();
  std::vector<cv::Point2f> predicted;
  for (const auto& p : map_points) {
    if (const auto uv = cam.project(T_camera_map * p)) predicted.emplace_back(uv->x(), uv->y());
  }
  cv::Rect roi;
  if (predicted.size() == map_points.size()) {
    const cv::Rect box = cv::boundingRect(predicted);
    const int margin = 20 + std::max(box.width / board.cols, box.height / board.rows) * 2;
    roi = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin);
  }
  return roi;
}

// The floor board's corners numbered by the first pose; a board not found or not where it is
// configured is a note.
void add_board_by_pose(const cv::Mat& bgr, const camera::CameraCalibration& calib, const ExtrinsicInputs& in,
                       const geometry::Transform& T_camera_map, CameraSolution& out) {
  const auto& fb = in.reference.board;
  const auto map_points =
      floor_board_points_map(fb, in.reference.point(1), in.reference.point(2), in.reference.point(3));
  const cv::Rect roi = predicted_board_roi(map_points, fb.board, calib, T_camera_map);
  const auto corners = find_floor_board(bgr, fb.board, roi);
  if (!corners) {
    out.notes.push_back("no " + board_name(fb.board) + " board found");
    return;
  }
  double rms = 0;
  if (const auto px =
          number_board_by_pose(*corners, fb.board.cols, fb.board.rows, fb, map_points, calib, T_camera_map, &rms)) {
    for (size_t i = 0; i < map_points.size(); ++i) add(out, map_points[i], (*px)[i], in.board_corner_sigma_px);
    out.board_corners_used = static_cast<int>(map_points.size());
  } else {
    out.notes.push_back("the " + board_name(fb.board) +
                        " board was found but does not match its configured place"
                        " (first pose predicts it " +
                        std::to_string(rms) + " px away): check the board section");
  }
}

CameraSolution solve_all(const cv::Mat& bgr, const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  CameraSolution out;
  const auto blobs = find_blobs(bgr, in);
  out.blobs_detected = static_cast<int>(blobs.px.size());
  if (!in.reference.tags.empty()) add_tags(bgr, in, out);
  geometry::Transform T_camera_map;
  if (out.tag_corners_used > 0) {
    // The tags give a first pose without any numbering; it numbers every visible blob.
    T_camera_map = solve_pnp(out.points_map, out.pixels, calib, in.pnp).T_camera_map;
    add_points_by_pose(blobs, calib, in, T_camera_map, out);
  } else {
    if (!in.reference.tags.empty()) out.notes.push_back("none of the configured tags is visible");
    T_camera_map = add_points_by_association(blobs, calib, in, out);
  }
  if (in.reference.has_board) add_board_by_pose(bgr, calib, in, T_camera_map, out);
  out.pose = solve_pnp(out.points_map, out.pixels, calib, in.pnp, out.sigmas_px);
  return out;
}

}  // namespace

std::vector<std::vector<Eigen::Vector2d>> board_grid_symmetries(const std::vector<cv::Point2f>& detected, int dc,
                                                                int dr, const BoardSpec& board) {
  const int cols = board.cols, rows = board.rows;
  if (static_cast<int>(detected.size()) != dc * dr) {
    throw std::invalid_argument("board numbering: the detected grid does not hold its corner count");
  }
  // Optional transpose, then flips of rows and columns: board (r, c) -> detected grid (r', c').
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (int transpose = 0; transpose < 2; ++transpose) {
    if ((transpose ? dr : dc) != cols || (transpose ? dc : dr) != rows) continue;
    for (int flip = 0; flip < 4; ++flip) {
      std::vector<Eigen::Vector2d> px;
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) {
          const int rr = (flip & 1) ? rows - 1 - r : r, cc = (flip & 2) ? cols - 1 - c : c;
          const cv::Point2f q = transpose ? detected[cc * dc + rr] : detected[rr * dc + cc];
          px.emplace_back(q.x, q.y);
        }
      out.push_back(std::move(px));
    }
  }
  return out;
}

std::optional<std::vector<Eigen::Vector2d>> number_board_by_pose(const std::vector<cv::Point2f>& detected, int dc,
                                                                 int dr, const FloorBoard& board,
                                                                 const std::vector<Eigen::Vector3d>& map_points,
                                                                 const camera::CameraCalibration& calib,
                                                                 const geometry::Transform& T_camera_map,
                                                                 double* rms_out) {
  const int cols = board.board.cols, rows = board.board.rows;
  if (static_cast<int>(detected.size()) != dc * dr || static_cast<int>(map_points.size()) != cols * rows) {
    throw std::invalid_argument("board numbering: corner counts do not match the board size");
  }
  const auto cam = calib.pinhole();
  std::vector<Eigen::Vector2d> predicted;
  for (const auto& p : map_points) {
    const auto uv = cam.project(T_camera_map * p);
    if (!uv) return std::nullopt;
    predicted.push_back(*uv);
  }
  double spacing = std::numeric_limits<double>::infinity();
  for (int r = 0; r < dr; ++r)
    for (int c = 0; c < dc; ++c) {
      if (c + 1 < dc) spacing = std::min<double>(spacing, cv::norm(detected[r * dc + c + 1] - detected[r * dc + c]));
      if (r + 1 < dr) spacing = std::min<double>(spacing, cv::norm(detected[(r + 1) * dc + c] - detected[r * dc + c]));
    }
  double best = std::numeric_limits<double>::infinity(), second = best;
  std::vector<Eigen::Vector2d> best_px;
  for (auto& px : board_grid_symmetries(detected, dc, dr, board.board)) {
    double ss = 0;
    for (size_t k = 0; k < px.size(); ++k) ss += (px[k] - predicted[k]).squaredNorm();
    const double rms = std::sqrt(ss / px.size());
    if (rms < best) {
      second = best, best = rms, best_px = std::move(px);
    } else {
      second = std::min(second, rms);
    }
  }
  if (rms_out) *rms_out = best;
  if (best_px.empty() || !(best < spacing / 3.0) || !(second > 2.0 * best)) return std::nullopt;
  return best_px;
}

CameraSolution solve_camera_from_image(const std::string& method, const cv::Mat& bgr,
                                       const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  if (std::find(extrinsic_methods().begin(), extrinsic_methods().end(), method) == extrinsic_methods().end()) {
    throw std::invalid_argument("unknown extrinsic method '" + method + "': use points, board, tags or all");
  }
  if (bgr.empty()) throw std::invalid_argument("no image: check that the camera streams");
  if (bgr.type() != CV_8UC3) throw std::invalid_argument("extrinsic calibration needs a BGR8 image");
  if (bgr.cols != calib.width || bgr.rows != calib.height) {
    throw std::invalid_argument("image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                " but the intrinsic calibration is for " + std::to_string(calib.width) + "x" +
                                std::to_string(calib.height) + ": recalibrate or fix the stream resolution");
  }
  CameraSolution out = method == "points"  ? solve_points(bgr, calib, in)
                       : method == "board" ? solve_board(bgr, calib, in)
                       : method == "tags"  ? solve_tags(bgr, calib, in)
                                           : solve_all(bgr, calib, in);
  out.method = method;
  return out;
}

BaResult refine_solutions_jointly(const std::vector<CameraSolution>& solutions,
                                  const std::vector<camera::CameraCalibration>& calibrations,
                                  const std::vector<std::string>& names, const BaOptions& options) {
  if (calibrations.size() != solutions.size() || names.size() != solutions.size()) {
    throw std::invalid_argument("joint refinement: one calibration and one name per camera solution");
  }
  std::vector<BaCamera> cams;
  std::vector<BaPoint> points;
  std::vector<BaObservation> obs;
  for (size_t k = 0; k < solutions.size(); ++k) {
    const auto& sol = solutions[k];
    cams.push_back({names[k], calibrations[k], sol.pose.T_camera_map});
    for (size_t j = 0; j < sol.points_map.size(); ++j) {
      const double sigma = j < sol.sigmas_px.size() ? sol.sigmas_px[j] : 1.0;
      obs.push_back({static_cast<int>(k), static_cast<int>(points.size()), sol.pixels[j], sigma});
      points.push_back({sol.points_map[j], true});
    }
  }
  return refine_jointly(cams, points, obs, options);
}

}  // namespace mcl::calib
