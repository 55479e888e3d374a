#include "multicam_localization/calib/rig_target.hpp"

#include "multicam_localization/calib/board.hpp"
#include "multicam_localization/detect/apriltag_detector.hpp"

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace mcl::calib {
namespace {

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) out.push_back(part);
  if (!text.empty() && text.back() == sep) out.emplace_back();
  return out;
}

double positive_number(const std::string& text, const std::string& what, const std::string& spec) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(v > 0) || !std::isfinite(v))
    throw std::invalid_argument("target '" + spec + "': " + what + " '" + text + "' is not a positive number");
  return v;
}

void parse_grid(const std::string& text, const std::string& spec, int& cols, int& rows) {
  const auto x = text.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("");
    size_t a = 0, b = 0;
    cols = std::stoi(text.substr(0, x), &a);
    rows = std::stoi(text.substr(x + 1), &b);
    if (a != x || b != text.size() - x - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("target '" + spec + "': '" + text + "' is not COLSxROWS (e.g. 9x6)");
  }
}

const std::map<std::string, int>& aruco_dictionaries() {
  static const std::map<std::string, int> names = {{"DICT_4X4_50", cv::aruco::DICT_4X4_50},
                                                   {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
                                                   {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
                                                   {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
                                                   {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
                                                   {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
                                                   {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
                                                   {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
                                                   {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
                                                   {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
                                                   {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
                                                   {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
                                                   {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
                                                   {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
                                                   {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
                                                   {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
                                                   {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
                                                   {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11}};
  return names;
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double aprilgrid_gap(const TargetSpec& s) { return s.spacing_ratio * s.square_m; }

// `parts`: the spec split at ':', kind first; `text`: the whole spec, for the error messages.
TargetSpec parse_chessboard(const std::vector<std::string>& parts, const std::string& text) {
  if (parts.size() != 3) throw std::invalid_argument("target '" + text + "': expected chessboard:COLSxROWS:SQUARE_M");
  TargetSpec s;
  s.kind = TargetKind::chessboard;
  parse_grid(parts[1], text, s.cols, s.rows);
  s.square_m = positive_number(parts[2], "square size", text);
  if (s.cols < 2 || s.rows < 2)
    throw std::invalid_argument("target '" + text + "': a chessboard needs at least 2x2 inner corners");
  if (s.cols == s.rows)
    throw std::invalid_argument("target '" + text +
                                "': a square chessboard's orientation cannot be told apart in rig calibration; use one "
                                "with different column and row counts (e.g. 9x6)");
  return s;
}

TargetSpec parse_charuco(const std::vector<std::string>& parts, const std::string& text) {
  if (parts.size() != 5 && parts.size() != 6)
    throw std::invalid_argument("target '" + text + "': expected charuco:COLSxROWS:SQUARE_M:MARKER_M:DICT[:inverted]");
  TargetSpec s;
  s.kind = TargetKind::charuco;
  parse_grid(parts[1], text, s.cols, s.rows);
  s.square_m = positive_number(parts[2], "square size", text);
  s.marker_m = positive_number(parts[3], "marker size", text);
  s.dictionary = parts[4];
  if (!aruco_dictionaries().count(s.dictionary)) {
    std::string known;
    for (const auto& [name, id] : aruco_dictionaries()) known += (known.empty() ? "" : ", ") + name;
    throw std::invalid_argument("target '" + text + "': unknown aruco dictionary '" + s.dictionary +
                                "' (known: " + known + ")");
  }
  if (parts.size() == 6) {
    if (parts[5] != "inverted")
      throw std::invalid_argument("target '" + text + "': the 6th field may only be 'inverted'");
    s.inverted = true;
  }
  if (s.cols < 2 || s.rows < 2)
    throw std::invalid_argument("target '" + text + "': a ChArUco board needs at least 2x2 squares");
  if (s.marker_m >= s.square_m)
    throw std::invalid_argument("target '" + text + "': the marker must be smaller than the square");
  const int markers = (s.cols * s.rows) / 2;
  const auto dict = cv::aruco::getPredefinedDictionary(aruco_dictionaries().at(s.dictionary));
  if (markers > dict->bytesList.rows)
    throw std::invalid_argument("target '" + text + "': the board needs " + std::to_string(markers) + " markers, " +
                                s.dictionary + " has " + std::to_string(dict->bytesList.rows));
  return s;
}

TargetSpec parse_aprilgrid(const std::vector<std::string>& parts, const std::string& text) {
  if (parts.size() != 4)
    throw std::invalid_argument("target '" + text + "': expected aprilgrid:COLSxROWS:TAG_M:SPACING_RATIO");
  TargetSpec s;
  s.kind = TargetKind::aprilgrid;
  parse_grid(parts[1], text, s.cols, s.rows);
  s.square_m = positive_number(parts[2], "tag size", text);
  s.spacing_ratio = positive_number(parts[3], "spacing ratio", text);
  if (s.cols < 1 || s.rows < 1 || s.cols * s.rows > 587)
    throw std::invalid_argument("target '" + text + "': an AprilGrid has 1..587 tags (tag36h11)");
  // Each tag needs its one-cell white border (1/8 of the tag) on both sides of a gap.
  if (s.spacing_ratio < 0.25)
    throw std::invalid_argument("target '" + text + "': the spacing ratio must be at least 0.25");
  return s;
}

}  // namespace

TargetSpec TargetSpec::parse(const std::string& text) {
  const auto parts = split(text, ':');
  const std::string kind = parts.empty() ? "" : parts[0];
  if (kind == "chessboard") return parse_chessboard(parts, text);
  if (kind == "charuco") return parse_charuco(parts, text);
  if (kind == "aprilgrid") return parse_aprilgrid(parts, text);
  throw std::invalid_argument(
      "target '" + text +
      "': unknown kind (expected chessboard:COLSxROWS:SQUARE_M, "
      "charuco:COLSxROWS:SQUARE_M:MARKER_M:DICT[:inverted] or aprilgrid:COLSxROWS:TAG_M:SPACING_RATIO)");
}

std::string TargetSpec::to_string() const {
  const std::string grid = std::to_string(cols) + "x" + std::to_string(rows);
  switch (kind) {
    case TargetKind::chessboard:
      return "chessboard:" + grid + ":" + fmt(square_m);
    case TargetKind::charuco:
      return "charuco:" + grid + ":" + fmt(square_m) + ":" + fmt(marker_m) + ":" + dictionary +
             (inverted ? ":inverted" : "");
    case TargetKind::aprilgrid:
      return "aprilgrid:" + grid + ":" + fmt(square_m) + ":" + fmt(spacing_ratio);
  }
  return "";
}

int TargetSpec::corner_count() const {
  switch (kind) {
    case TargetKind::chessboard:
      return cols * rows;
    case TargetKind::charuco:
      return (cols - 1) * (rows - 1);
    case TargetKind::aprilgrid:
      return 4 * cols * rows;
  }
  return 0;
}

std::vector<cv::Point3f> TargetSpec::object_points() const {
  std::vector<cv::Point3f> pts;
  pts.reserve(corner_count());
  switch (kind) {
    case TargetKind::chessboard:
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) pts.emplace_back(c * square_m, r * square_m, 0.f);
      break;
    case TargetKind::charuco:  // OpenCV's chessboardCorners: id r * (cols - 1) + c
      for (int r = 0; r < rows - 1; ++r)
        for (int c = 0; c < cols - 1; ++c) pts.emplace_back((c + 1) * square_m, (r + 1) * square_m, 0.f);
      break;
    case TargetKind::aprilgrid: {
      const double pitch = square_m + aprilgrid_gap(*this);
      for (int id = 0; id < cols * rows; ++id) {
        const double x0 = (id % cols) * pitch, y0 = (id / cols) * pitch;
        // bottom-left, bottom-right, top-right, top-left (counter-clockwise seen from the front)
        pts.emplace_back(x0, y0, 0.f);
        pts.emplace_back(x0 + square_m, y0, 0.f);
        pts.emplace_back(x0 + square_m, y0 + square_m, 0.f);
        pts.emplace_back(x0, y0 + square_m, 0.f);
      }
      break;
    }
  }
  return pts;
}

std::vector<int> TargetSpec::rotated_ids() const {
  const int n = corner_count();
  std::vector<int> ids(n);
  for (int i = 0; i < n; ++i) ids[i] = kind == TargetKind::chessboard ? n - 1 - i : i;
  return ids;
}

cv::Size2d TargetSpec::board_size_m() const {
  switch (kind) {
    case TargetKind::chessboard:
      return {(cols + 1) * square_m, (rows + 1) * square_m};
    case TargetKind::charuco:
      return {cols * square_m, rows * square_m};
    case TargetKind::aprilgrid: {
      const double g = aprilgrid_gap(*this);
      return {cols * square_m + (cols + 1) * g, rows * square_m + (rows + 1) * g};
    }
  }
  return {};
}

cv::Point2d TargetSpec::texture_m(const cv::Point3f& p) const {
  switch (kind) {
    case TargetKind::chessboard:
      return {p.x + square_m, p.y + square_m};
    case TargetKind::charuco:
      return {p.x, p.y};
    case TargetKind::aprilgrid: {
      const double g = aprilgrid_gap(*this);
      return {p.x + g, board_size_m().height - g - p.y};  // y up on the board, down on the texture
    }
  }
  return {};
}

struct TargetDetector::Impl {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::CharucoBoard> charuco;
  std::unique_ptr<detect::AprilTagDetector> apriltag;
};

TargetDetector::TargetDetector(TargetSpec spec, int min_corners)
    : spec_(std::move(spec)), min_corners_(std::max(min_corners, 4)), impl_(std::make_unique<Impl>()) {
  if (spec_.kind == TargetKind::charuco) {
    impl_->dictionary = cv::aruco::getPredefinedDictionary(aruco_dictionaries().at(spec_.dictionary));
    impl_->charuco = cv::aruco::CharucoBoard::create(spec_.cols, spec_.rows, static_cast<float>(spec_.square_m),
                                                     static_cast<float>(spec_.marker_m), impl_->dictionary);
  } else if (spec_.kind == TargetKind::aprilgrid) {
    detect::AprilTagParams p;
    p.family = "tag36h11";
    p.decimate = 1.0;  // waved boards are often small in the image
    impl_->apriltag = std::make_unique<detect::AprilTagDetector>(p);
  }
}

TargetDetector::~TargetDetector() = default;

namespace {

// Corner ids with their pixels, in detection order until sorted.
using IdPixels = std::vector<std::pair<int, cv::Point2f>>;

IdPixels chessboard_corners(const cv::Mat& grey, const TargetSpec& spec) {
  BoardSpec board;
  board.cols = spec.cols;
  board.rows = spec.rows;
  board.square_size_m = spec.square_m;
  IdPixels found;
  const auto corners = find_board_corners(grey, board, true);
  if (corners)
    for (size_t i = 0; i < corners->size(); ++i) found.emplace_back(static_cast<int>(i), (*corners)[i]);
  return found;
}

// OpenCV 4.6 returns interpolated ChArUco corners about +0.5 px off in x and y (measured on rendered
// boards in test_rig_target); refined again here with cornerSubPix, in a window that stays inside
// the squares' corner region (the markers begin (square - marker) / 2 away).
void refine_charuco_corners(const cv::Mat& input, const std::vector<std::vector<cv::Point2f>>& marker_corners,
                            const TargetSpec& spec, std::vector<cv::Point2f>& corners) {
  double marker_px = 0;
  for (const auto& m : marker_corners) marker_px += cv::norm(m[0] - m[1]) + cv::norm(m[1] - m[2]);
  marker_px /= 2.0 * marker_corners.size();
  const double square_px = marker_px * spec.square_m / spec.marker_m;
  const int half = std::clamp(static_cast<int>(0.9 * (square_px - marker_px) / 2), 2, 12);
  cv::cornerSubPix(input, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 40, 0.001));
}

IdPixels charuco_corners(const cv::Mat& grey, const TargetSpec& spec, const cv::Ptr<cv::aruco::Dictionary>& dictionary,
                         const cv::Ptr<cv::aruco::CharucoBoard>& board) {
  IdPixels found;
  cv::Mat input;  // never the caller's image: inverting in place would change it
  if (spec.inverted)
    cv::bitwise_not(grey, input);
  else
    input = grey;
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  auto params = cv::aruco::DetectorParameters::create();
  cv::aruco::detectMarkers(input, dictionary, marker_corners, marker_ids, params);
  if (marker_ids.empty()) return found;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, input, board, corners, ids);
  if (ids.empty()) return found;
  refine_charuco_corners(input, marker_corners, spec, corners);
  for (size_t i = 0; i < ids.size(); ++i) found.emplace_back(ids[i], corners[i]);
  return found;
}

IdPixels aprilgrid_corners(const cv::Mat& grey, const TargetSpec& spec, const detect::AprilTagDetector& apriltag) {
  IdPixels found;
  const auto tags = apriltag.detect(grey);
  std::map<int, int> seen;
  for (const auto& o : tags.observations) seen[o.label]++;
  for (const auto& o : tags.observations) {
    if (o.label < 0 || o.label >= spec.cols * spec.rows || seen[o.label] != 1 || o.corners.size() != 4) continue;
    // libapriltag's corners run bottom-left, bottom-right, top-right, top-left of the printed
    // tag, as our ids do (test_rig_target checks it on a rendered grid).
    for (int k = 0; k < 4; ++k)
      found.emplace_back(4 * o.label + k,
                         cv::Point2f(static_cast<float>(o.corners[k].x()), static_cast<float>(o.corners[k].y())));
  }
  return found;
}

// Other tag36h11 tags in the scene (floor tags with the grid's ids) are not on the grid's plane
// where it is: keeps the tags whose four corners fit one homography of the grid. `found` sorted by id.
void keep_tags_on_grid_plane(const TargetSpec& spec, IdPixels& found) {
  const auto object = spec.object_points();
  std::vector<cv::Point2f> board_xy, px;
  for (const auto& [id, p] : found) board_xy.emplace_back(object[id].x, object[id].y), px.push_back(p);
  double side_px = 0;
  for (size_t i = 0; i + 1 < found.size(); i += 4) side_px += cv::norm(found[i].second - found[i + 1].second);
  side_px /= static_cast<double>(found.size() / 4);
  std::vector<uchar> inlier;
  const cv::Mat H = cv::findHomography(board_xy, px, cv::RANSAC, std::max(2.0, 0.1 * side_px), inlier, 2000, 0.999);
  if (!H.empty()) {
    IdPixels kept;
    for (size_t i = 0; i + 3 < found.size(); i += 4)
      if (inlier[i] && inlier[i + 1] && inlier[i + 2] && inlier[i + 3])
        for (size_t k = 0; k < 4; ++k) kept.push_back(found[i + k]);
    found.swap(kept);
  }
}

}  // namespace

TargetView TargetDetector::detect(const cv::Mat& image) const {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("target detection needs an 8-bit grey or BGR image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  IdPixels found;
  switch (spec_.kind) {
    case TargetKind::chessboard:
      found = chessboard_corners(grey, spec_);
      break;
    case TargetKind::charuco:
      found = charuco_corners(grey, spec_, impl_->dictionary, impl_->charuco);
      break;
    case TargetKind::aprilgrid:
      found = aprilgrid_corners(grey, spec_, *impl_->apriltag);
      break;
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  if (spec_.kind == TargetKind::aprilgrid && found.size() >= 8) keep_tags_on_grid_plane(spec_, found);
  TargetView view;
  if (static_cast<int>(found.size()) < min_corners_) return view;
  for (const auto& [id, px] : found) {
    if (!view.ids.empty() && view.ids.back() == id) continue;
    view.ids.push_back(id);
    view.pixels.push_back(px);
  }
  return view;
}

namespace {

// Black coverage per pixel of a rendered target: rectangles never overlap, so their exact area
// coverages add up.
struct Coverage {
  cv::Mat black;  // CV_32F, the size of the image
  double px_per_m;
  int margin_px;

  // Exact area coverage of a texture-metre rectangle.
  void fill_rect(double x0_m, double y0_m, double x1_m, double y1_m) {
    const double ax = margin_px + x0_m * px_per_m - 0.5, bx = margin_px + x1_m * px_per_m - 0.5;
    const double ay = margin_px + y0_m * px_per_m - 0.5, by = margin_px + y1_m * px_per_m - 0.5;
    for (int y = std::max(0, static_cast<int>(std::floor(ay)));
         y <= std::min(black.rows - 1, static_cast<int>(std::ceil(by))); ++y) {
      const double cy = std::clamp(std::min(by, y + 0.5) - std::max(ay, y - 0.5), 0.0, 1.0);
      for (int x = std::max(0, static_cast<int>(std::floor(ax)));
           x <= std::min(black.cols - 1, static_cast<int>(std::ceil(bx))); ++x) {
        const double cx = std::clamp(std::min(bx, x + 0.5) - std::max(ax, x - 0.5), 0.0, 1.0);
        const double a = cx * cy;
        if (a <= 0) continue;
        black.at<float>(y, x) += static_cast<float>(a);
      }
    }
  }

  // The black squares of a checkerboard pattern of `rows` x `cols` squares, square (0, 0) black.
  void fill_black_squares(int rows, int cols, double square_m) {
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        if (((r + c) & 1) == 0) fill_rect(c * square_m, r * square_m, (c + 1) * square_m, (r + 1) * square_m);
  }

  // A marker's black cells (`bits` < 128, cells x cells) from its top-left corner, cell by cell.
  void fill_dark_cells(const cv::Mat& bits, int cells, const cv::Point2d& tl_m, double cell_m) {
    for (int v = 0; v < cells; ++v)
      for (int u = 0; u < cells; ++u)
        if (bits.at<uchar>(v, u) < 128)
          fill_rect(tl_m.x + u * cell_m, tl_m.y + v * cell_m, tl_m.x + (u + 1) * cell_m, tl_m.y + (v + 1) * cell_m);
  }
};

// OpenCV's layout: square (0, 0) black, a marker in every white square; drawn here cell by cell so
// that every pixel's coverage is exact.
void draw_charuco(const TargetSpec& spec, Coverage& coverage) {
  const auto dict = cv::aruco::getPredefinedDictionary(aruco_dictionaries().at(spec.dictionary));
  const auto board = cv::aruco::CharucoBoard::create(spec.cols, spec.rows, static_cast<float>(spec.square_m),
                                                     static_cast<float>(spec.marker_m), dict);
  coverage.fill_black_squares(spec.rows, spec.cols, spec.square_m);
  const int cells = dict->markerSize + 2;
  const double cell_m = spec.marker_m / cells;
  for (size_t i = 0; i < board->ids.size(); ++i) {
    cv::Mat bits;
    cv::aruco::drawMarker(dict, board->ids[i], cells, bits, 1);
    const cv::Point3f tl = board->objPoints[i][0];
    coverage.fill_dark_cells(bits, cells, cv::Point2d(tl.x, tl.y), cell_m);
  }
}

// tag36h11 bits from OpenCV's copy of the family (same ids as libapriltag's), turned by 180
// degrees: OpenCV draws these tags upside down with respect to libapriltag's apriltag_to_image
// (the printed orientation, checked cell by cell for id 0), whose image_u8 Debian's
// libapriltag cannot free (image_u8_destroy is not exported).
void draw_aprilgrid(const TargetSpec& spec, Coverage& coverage) {
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  const auto pts = spec.object_points();
  const int cells = dict->markerSize + 2;  // 8: the black border and 6x6 data cells
  const double cell_m = spec.square_m / cells;
  for (int id = 0; id < spec.cols * spec.rows; ++id) {
    cv::Mat bits;
    cv::aruco::drawMarker(dict, id, cells, bits, 1);
    cv::rotate(bits, bits, cv::ROTATE_180);
    const cv::Point2d tl = spec.texture_m(pts[4 * id + 3]);  // the tag's top-left corner
    coverage.fill_dark_cells(bits, cells, tl, cell_m);
  }
}

}  // namespace

cv::Mat render_target(const TargetSpec& spec, double px_per_m, int margin_px) {
  const cv::Size2d size_m = spec.board_size_m();
  const cv::Size inner(static_cast<int>(std::lround(size_m.width * px_per_m)),
                       static_cast<int>(std::lround(size_m.height * px_per_m)));
  cv::Mat out(inner.height + 2 * margin_px, inner.width + 2 * margin_px, CV_8UC1, cv::Scalar(255));
  Coverage coverage{cv::Mat(out.size(), CV_32F, cv::Scalar(0)), px_per_m, margin_px};
  switch (spec.kind) {
    case TargetKind::chessboard:
      coverage.fill_black_squares(spec.rows + 1, spec.cols + 1, spec.square_m);
      break;
    case TargetKind::charuco:
      draw_charuco(spec, coverage);
      break;
    case TargetKind::aprilgrid:
      draw_aprilgrid(spec, coverage);
      break;
  }
  const cv::Mat& black = coverage.black;
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      out.at<uchar>(y, x) = cv::saturate_cast<uchar>(255.0 * (1.0 - std::min(1.0f, black.at<float>(y, x))));
  if (spec.inverted) cv::bitwise_not(out, out);
  return out;
}

}  // namespace mcl::calib
