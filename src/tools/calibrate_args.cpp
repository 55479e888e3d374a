// Helpers the calibrate-* subcommands share (calibrate_args.hpp).
#include "calibrate_args.hpp"

#include "multicam_localization/calib/calib_files.hpp"
#include "multicam_localization/io/atomic_file.hpp"

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <stdexcept>

namespace mcl::tools {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

calib::BoardSpec board_from(const ParsedArgs& args) {
  try {
    return calib::BoardSpec::parse(args.require("board"), args.get_double("square", 0.025));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

calib::IntrinsicOptions intrinsic_options(const ParsedArgs& args) {
  calib::IntrinsicOptions o;
  o.fix_aspect_ratio = args.flag("fix-aspect-ratio");
  o.zero_tangential = args.flag("zero-tangent");
  o.rational_model = args.flag("rational");
  o.fix_k3 = args.flag("fix-k3");
  o.fix_principal_point = args.flag("fix-principal-point");
  o.fisheye = args.flag("fisheye");
  o.outlier_factor = args.get_double("outlier-factor", 3.0);
  o.focal_length_mm = args.get_double("focal-mm", 0.0);
  o.sensor_width_mm = args.get_double("sensor-width-mm", 0.0);
  if (o.rational_model && o.fisheye) throw UsageError("--rational and --fisheye are different models: pick one");
  return o;
}

calib::CornerRefinement refinement_from(const ParsedArgs& args) {
  return {static_cast<int>(args.get_int("subpix-window", 0)), args.get_double("subpix-eps", 0.001)};
}

LoadedViews load_views(const std::vector<std::string>& paths, const calib::BoardSpec& board,
                       const calib::CornerRefinement& refinement) {
  LoadedViews v;
  const auto t0 = Clock::now();
  for (const auto& path : paths) {
    const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw std::runtime_error("cannot read image '" + path + "'");
    if (v.size.area() == 0) v.size = img.size();
    if (img.size() != v.size) {
      throw std::runtime_error("image '" + path + "' is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                               ", the first was " + std::to_string(v.size.width) + "x" + std::to_string(v.size.height) +
                               ": calibrate one resolution at a time");
    }
    auto c = calib::find_board_corners(img, board, true, refinement);
    v.corners.push_back(c ? *c : std::vector<cv::Point2f>{});
  }
  v.detect_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return v;
}

void write_calibration(const std::string& path, const camera::CameraCalibration& c) {
  if (c.distortion_model == "equidistant") {
    // The camera module's validator knows pinhole models only; the YAML layout is the same.
    io::write_file_atomically(path, camera::camera_info_to_yaml(c));
  } else {
    camera::write_camera_info_file(path, c);
  }
}

const std::vector<OptionSpec>& intrinsic_flags() {
  static const std::vector<OptionSpec> flags{
      {"fix-aspect-ratio", "", "CALIB_FIX_ASPECT_RATIO (fx = fy)"},
      {"zero-tangent", "", "CALIB_ZERO_TANGENT_DIST"},
      {"rational", "", "rational_polynomial model (k1..k6)"},
      {"fix-k3", "", "CALIB_FIX_K3"},
      {"fix-principal-point", "", "CALIB_FIX_PRINCIPAL_POINT"},
      {"fisheye", "", "cv::fisheye model (equidistant)"},
      {"outlier-factor", "F", "reject views above F x median view RMS (0 = keep all; default 3)"},
      {"focal-mm", "MM", "lens focal length for the seed-001 eq. 6 check"},
      {"sensor-width-mm", "MM", "sensor width for the eq. 6 check"},
      {"subpix-window", "PX", "cornerSubPix half window (default: from the corner spacing)"},
      {"subpix-eps", "PX", "cornerSubPix stop criterion (default 0.001)"}};
  return flags;
}

std::vector<OptionSpec> with_flags(std::vector<OptionSpec> specs) {
  specs.insert(specs.end(), intrinsic_flags().begin(), intrinsic_flags().end());
  return specs;
}

}  // namespace mcl::tools
