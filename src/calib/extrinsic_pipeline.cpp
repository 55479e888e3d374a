#include "multicam_localization/calib/extrinsic_pipeline.hpp"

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

namespace {

std::vector<Eigen::Vector2d> find_blobs(const cv::Mat& bgr, const detect::BlobDetectorParams& params) {
  const auto set = detect::BlobDetector(params).detect(bgr);
  std::vector<Eigen::Vector2d> px;
  for (const auto& o : set.observations) px.push_back(o.pixel);
  return px;
}

}  // namespace

CameraSolution solve_camera_from_image(const std::string& method, const cv::Mat& bgr,
                                       const camera::CameraCalibration& calib, const ExtrinsicInputs& in) {
  if (bgr.empty()) throw std::invalid_argument("no image: check that the camera streams");
  if (bgr.cols != calib.width || bgr.rows != calib.height) {
    throw std::invalid_argument("image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                " but the intrinsic calibration is for " + std::to_string(calib.width) + "x" +
                                std::to_string(calib.height) + ": recalibrate or fix the stream resolution");
  }
  CameraSolution out;
  out.method = method;
  const auto blobs = find_blobs(bgr, in.blobs);
  out.blobs_detected = static_cast<int>(blobs.size());
  if (method == "points") {
    const auto assoc = associate_reference_points(in.reference.points_map, blobs, calib, in.max_numbering_rms_px);
    out.points_map = in.reference.points_map;
    for (int b : assoc.blob_of_point) out.pixels.push_back(blobs[b]);
    out.pose = solve_pnp(out.points_map, out.pixels, calib, in.pnp);
    return out;
  }
  if (method == "board") {
    if (!in.reference.has_board) {
      throw std::invalid_argument("method board needs a 'board' section in the reference points file");
    }
    const auto& fb = in.reference.board;
    // The detector's grid is cols x rows of the board as configured (its own orientation).
    const auto corners = find_board_corners(bgr, fb.board);
    if (!corners) {
      throw std::runtime_error("no " + std::to_string(fb.board.cols) + "x" + std::to_string(fb.board.rows) +
                               " board found: check the board size (inner corners) and that it is fully visible");
    }
    if (blobs.size() < 3) {
      throw std::runtime_error("found " + std::to_string(blobs.size()) +
                               " reference blobs; the board needs points 1, 2, 3 visible at its corners");
    }
    const auto map_points = floor_board_points_map(fb, in.reference.point(1), in.reference.point(2), in.reference.point(3));
    // Which blobs are points 1, 2, 3: the ordered triple whose numbering gives the best PnP.
    double best = std::numeric_limits<double>::infinity();
    PnpOptions quick = in.pnp;
    for (size_t a = 0; a < blobs.size(); ++a)
      for (size_t b = 0; b < blobs.size(); ++b)
        for (size_t c = 0; c < blobs.size(); ++c) {
          if (a == b || b == c || a == c) continue;
          const auto cv_pt = [&](size_t k) { return cv::Point2f(blobs[k].x(), blobs[k].y()); };
          std::vector<cv::Point2f> numbered;
          try {
            numbered = number_board_corners(*corners, fb.board.cols, fb.board.rows, fb.board, cv_pt(a), cv_pt(b), cv_pt(c));
          } catch (const std::invalid_argument&) {
            continue;
          }
          std::vector<Eigen::Vector2d> px;
          for (const auto& p : numbered) px.emplace_back(p.x, p.y);
          try {
            auto pose = solve_pnp(map_points, px, calib, quick);
            if (pose.rms_px < best) {
              best = pose.rms_px;
              out.pose = pose;
              out.pixels = px;
            }
          } catch (const std::exception&) {
          }
        }
    if (out.pixels.empty()) {
      throw std::runtime_error("the blobs seen do not number the board (points 1, 2, 3 must sit at three of its"
                               " corners): check the reference points and the board size");
    }
    out.points_map = map_points;
    return out;
  }
  if (method == "tags") {
    throw std::invalid_argument("method tags needs the AprilTag detector of the detect module, not available in this"
                                " build: use points or board");
  }
  throw std::invalid_argument("unknown extrinsic method '" + method + "': use points, board or tags");
}

}  // namespace mcl::calib
