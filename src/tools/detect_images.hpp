// What the detect-* subcommands of mcloc share: running a detector on every image argument.
// Output: one JSON object per image and line with --json (the ObservationSet JSON of
// observation.hpp plus "image" and "time_ms"); an image that cannot be read gives
// {"image", "ok": false, "error"} and exit code 1 after the others are processed.
#pragma once

#include "command.hpp"

#include "multicam_localization/detect/observation.hpp"

#include <opencv2/core.hpp>

#include <functional>

namespace mcl::tools {

/// Runs `detect` on every positional image (read with imread_flags), prints one object per image,
/// and with --draw writes the detections drawn; `extra` adds keys. Returns the exit code.
int for_each_image(const ParsedArgs& args, int imread_flags,
                   const std::function<detect::ObservationSet(const cv::Mat&)>& detect,
                   const std::function<void(const detect::ObservationSet&, nlohmann::json&)>& extra = {});

/// --draw DIR, the option every detect-* command takes.
inline OptionSpec draw_option() {
  return {"draw", "DIR", "also write <image>_detections.png with the detections drawn into DIR"};
}

}  // namespace mcl::tools
