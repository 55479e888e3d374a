#include "multicam_localization/calib/intrinsic_report.hpp"

#include <cstdio>

namespace mcl::calib {

std::string describe_progress(const CollectorProgress& p) {
  char line[512];
  std::snprintf(line, sizeof line,
                "%d views (%d frames, %d without board, %d blurred, %d duplicates), coverage x %.2f"
                " y %.2f size %.2f skew %.2f, rms estimate %.3f px",
                p.added, p.frames, p.no_board, p.blurred, p.duplicates, p.coverage.x, p.coverage.y, p.coverage.size,
                p.coverage.skew, p.rms_estimate_px);
  return line;
}

std::string warnings_suffix(const IntrinsicResult& result) {
  std::string notes;
  for (const auto& w : result.warnings) notes += "; " + w;
  return notes;
}

std::string intrinsic_rejection(const IntrinsicResult& result, double max_rms_px) {
  if (!(result.rms_px <= max_rms_px)) {
    return "RMS " + std::to_string(result.rms_px) + " px exceeds ~max_rms_px " + std::to_string(max_rms_px) +
           ": nothing saved; hold the board still, check ~board and ~square_size_m, collect sharper views" +
           warnings_suffix(result);
  }
  if (result.focal_check.checked && !result.focal_check.ok) {
    return "focal length check failed, nothing saved: " + result.focal_check.message;
  }
  return "";
}

}  // namespace mcl::calib
