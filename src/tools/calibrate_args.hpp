// Helpers the calibrate-* subcommands of mcloc share: option parsing into the calib module's
// options, loading board views, writing calibrations.
#pragma once

#include "command.hpp"

#include "multicam_localization/calib/intrinsic.hpp"
#include "multicam_localization/camera/camera_info.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mcl::tools {

/// A matrix as a JSON array of rows.
nlohmann::json matrix_json(const Eigen::MatrixXd& m);
/// --board COLSxROWS and --square M; a bad value is a UsageError.
calib::BoardSpec board_from(const ParsedArgs& args);
/// The intrinsic model flags (intrinsic_flags()) as IntrinsicOptions.
calib::IntrinsicOptions intrinsic_options(const ParsedArgs& args);
/// --subpix-window and --subpix-eps.
calib::CornerRefinement refinement_from(const ParsedArgs& args);

struct LoadedViews {
  std::vector<std::vector<cv::Point2f>> corners;  // empty entry = no board found
  cv::Size size;
  double detect_s = 0;
};
/// Reads every image (one resolution) and finds the board in each; throws naming a bad image.
LoadedViews load_views(const std::vector<std::string>& paths, const calib::BoardSpec& board,
                       const calib::CornerRefinement& refinement);
/// Writes a camera_info YAML atomically (an equidistant model too).
void write_calibration(const std::string& path, const camera::CameraCalibration& c);

/// The intrinsic model's options, shared by calibrate-intrinsics and calibrate-stereo (a function:
/// the commands register during static initialization, before another file's globals exist).
const std::vector<OptionSpec>& intrinsic_flags();
/// specs followed by intrinsic_flags().
std::vector<OptionSpec> with_flags(std::vector<OptionSpec> specs);

}  // namespace mcl::tools
