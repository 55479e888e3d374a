// mcloc disparity: disparity of a stereo pair (rectified through --calib if given) as a PFM file,
// with the time it took and the avoidance grid's answer.
#include "command.hpp"

#include "multicam_localization/stereo/avoidance.hpp"
#include "multicam_localization/stereo/disparity.hpp"
#include "multicam_localization/stereo/pfm.hpp"
#include "multicam_localization/stereo/rectification.hpp"

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>

namespace {

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// The matcher's parameters from the options; MatcherParams{}'s defaults are the stereo_avoidance
// node's (cfg/StereoAvoidance.cfg): 3WAY at half resolution with WLS, so the tool measures the
// pipeline the node runs.
mcl::stereo::MatcherParams matcher_params(const mcl::tools::ParsedArgs& args) {
  mcl::stereo::MatcherParams p;
  if (args.flag("wls") && args.flag("no-wls")) throw mcl::tools::UsageError("--wls and --no-wls: pick one");
  if (args.flag("no-wls")) p.wls = false;
  try {
    p.method = mcl::stereo::match_method_from_name(args.get("method", mcl::stereo::name_of(p.method)));
    p.scale = mcl::stereo::match_scale_from_name(args.get("scale", mcl::stereo::name_of(p.scale)));
  } catch (const std::invalid_argument& e) {
    throw mcl::tools::UsageError(e.what());
  }
  p.num_disparities = static_cast<int>(args.get_int("num-disparities", p.num_disparities));
  p.min_disparity = static_cast<int>(args.get_int("min-disparity", p.min_disparity));
  p.block_size =
      static_cast<int>(args.get_int("block-size", p.method == mcl::stereo::MatchMethod::kBm ? 7 : p.block_size));
  p.wls_lambda = args.get_double("lambda", p.wls_lambda);
  p.wls_sigma = args.get_double("sigma", p.wls_sigma);
  if (const std::string why = p.validate(); !why.empty()) throw mcl::tools::UsageError(why);
  return p;
}

// The avoidance grid on the disparity, as the node runs it (threat distance from the options).
nlohmann::json avoidance_json(const mcl::tools::ParsedArgs& args, const mcl::stereo::Rectifier& rectifier,
                              const mcl::stereo::DisparityResult& result) {
  mcl::stereo::AvoidanceParams ap;
  ap.threat_distance_m = args.get_double("threat-distance", ap.threat_distance_m);
  if (const std::string why = ap.validate(); !why.empty()) throw mcl::tools::UsageError(why);
  mcl::stereo::AvoidanceGrid grid(rectifier.geometry(), ap);
  const auto a = grid.update(result.disparity, result.valid_roi);
  nlohmann::json nearest = nlohmann::json::array();
  for (float v : a.nearest_m) nearest.push_back(finite_or_null(v));
  return {{"threat", a.threat},
          {"threat_distance_m", a.threat_distance_m},
          {"chosen_cell", a.chosen_cell},
          {"yaw_rad", a.yaw_rad},
          {"pitch_rad", a.pitch_rad},
          {"occupancy", a.occupancy},
          {"valid_fraction", a.valid_fraction},
          {"nearest_m", nearest}};
}

// Both images of the pair, read before either is checked.
std::pair<cv::Mat, cv::Mat> read_image_pair(const std::vector<std::string>& pos) {
  const cv::Mat left_raw = cv::imread(pos[0], cv::IMREAD_UNCHANGED),
                right_raw = cv::imread(pos[1], cv::IMREAD_UNCHANGED);
  if (left_raw.empty()) throw std::runtime_error("cannot read left image '" + pos[0] + "'");
  if (right_raw.empty()) throw std::runtime_error("cannot read right image '" + pos[1] + "'");
  if (left_raw.size() != right_raw.size()) throw std::runtime_error("left and right images differ in size");
  return {left_raw, right_raw};
}

// Without a calibration the pair is taken as rectified, with a nominal geometry for the grid.
mcl::stereo::StereoCalibration calibration_or_nominal(const mcl::tools::ParsedArgs& args, const cv::Mat& left_raw) {
  return args.has("calib")
             ? mcl::stereo::read_stereo_calibration_file(args.get("calib"))
             : mcl::stereo::rectified_pair_calibration(left_raw.cols, left_raw.rows, 1.0, (left_raw.cols - 1) / 2.0,
                                                       (left_raw.rows - 1) / 2.0, 1.0, (left_raw.cols - 1) / 2.0);
}

double valid_fraction(const cv::Mat& disparity) {
  long valid = 0;
  for (int y = 0; y < disparity.rows; ++y)
    for (int x = 0; x < disparity.cols; ++x) valid += std::isfinite(disparity.at<float>(y, x));
  return static_cast<double>(valid) / disparity.total();
}

// Bad-pixel rates against the ground truth, right of the columns no disparity can reach.
nlohmann::json ground_truth_json(const std::string& path, const mcl::stereo::MatcherParams& p, const cv::Mat& disparity,
                                 const cv::Size& image_size) {
  const auto s =
      mcl::stereo::bad_pixel_stats(disparity, mcl::stereo::read_ground_truth_disparity(path),
                                   cv::Rect(p.min_disparity + p.num_disparities, 0,
                                            image_size.width - p.min_disparity - p.num_disparities, image_size.height));
  return {{"bad1", s.bad1},
          {"bad2", s.bad2},
          {"density", s.density},
          {"mean_abs_error_px", s.mean_abs_error_px},
          {"evaluated", s.evaluated}};
}

// What ran, on what, and how long each step took.
nlohmann::json run_json(const std::string& out_path, const cv::Mat& left, const mcl::stereo::MatcherParams& p,
                        bool remapped, double rectify_ms, const mcl::stereo::DisparityResult& result) {
  return {{"out", out_path},
          {"width", left.cols},
          {"height", left.rows},
          {"method", mcl::stereo::name_of(p.method)},
          {"scale", mcl::stereo::name_of(p.scale)},
          {"wls", p.wls},
          {"min_disparity", p.min_disparity},
          {"num_disparities", p.num_disparities},
          {"block_size", p.block_size},
          {"remapped", remapped},
          {"time_ms",
           {{"rectify", rectify_ms},
            {"left", result.times.left_ms},
            {"right", result.times.right_ms},
            {"wls", result.times.wls_ms},
            {"disparity_total", result.times.total_ms},
            {"total", rectify_ms + result.times.total_ms}}}};
}

int run_disparity(const mcl::tools::ParsedArgs& args) {
  const auto& pos = args.positional();
  if (pos.size() != 2) throw mcl::tools::UsageError("expects two images: LEFT RIGHT");
  const std::string out_path = args.require("out");
  const mcl::stereo::MatcherParams p = matcher_params(args);

  const auto [left_raw, right_raw] = read_image_pair(pos);
  mcl::stereo::StereoCalibration calib = calibration_or_nominal(args, left_raw);
  mcl::stereo::Rectifier rectifier(calib);
  mcl::stereo::DisparityMatcher matcher(p);
  cv::Mat left, right;
  const auto t0 = std::chrono::steady_clock::now();
  rectifier.rectify(left_raw, right_raw, left, right);
  const auto t1 = std::chrono::steady_clock::now();
  const auto& result = matcher.compute(left, right);
  const double rectify_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  mcl::stereo::write_pfm(out_path, result.disparity);

  nlohmann::json out = run_json(out_path, left, p, !rectifier.is_identity(), rectify_ms, result);
  out["valid_fraction"] = valid_fraction(result.disparity);
  if (args.has("ground-truth")) {
    out["ground_truth"] = ground_truth_json(args.get("ground-truth"), p, result.disparity, left.size());
  }
  if (args.has("calib")) {
    out["avoidance"] = avoidance_json(args, rectifier, result);
  } else {
    out["avoidance"] = nullptr;
    out["avoidance_note"] = "needs --calib (depths come from the rectified focal length and baseline)";
  }
  mcl::tools::emit(args, out);
  return 0;
}

MCLOC_COMMAND({"disparity",
               "disparity of a stereo pair as PFM (pixels, invalid = +inf), its time and the avoidance grid",
               "[--method bm|sgbm|sgbm3way|hh|hh4] [--no-wls] [--scale full|half_right|half] [--num-disparities N] "
               "[--block-size B] [--calib stereo.yaml] [--ground-truth gt.png] --out disp.pfm [--json] LEFT RIGHT",
               {{"method", "name", "matcher: bm, sgbm, sgbm3way (default), hh, hh4"},
                {"wls", "", "WLS filter with left-right confidence (ximgproc; the default)"},
                {"no-wls", "", "no WLS filter: the matcher's own disparity"},
                {"scale", "name", "matching resolution: full, half_right, half (default, WLS at full resolution)"},
                {"num-disparities", "N", "search range in px, multiple of 16 (default 64)"},
                {"min-disparity", "N", "smallest disparity searched (default 0)"},
                {"block-size", "B", "odd block side (default 3; 7 for bm)"},
                {"lambda", "L", "WLS lambda (default 1000)"},
                {"sigma", "S", "WLS sigma colour (default 0.6)"},
                {"calib", "stereo.yaml", "left/right camera_info (paths or inline): rectify and enable the grid"},
                {"threat-distance", "m", "avoidance: obstacles nearer than this (default 1.5 m)"},
                {"ground-truth", "gt.png", "disparity ground truth in px (PNG, 0 = unknown, or PFM): bad-pixel rates"},
                {"out", "disp.pfm", "output disparity (Middlebury PFM)"}},
               run_disparity});

}  // namespace
