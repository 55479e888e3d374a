// Running a detector on every image argument (detect_images.hpp).
#include "detect_images.hpp"

#include "multicam_localization/detect/draw.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <filesystem>
#include <iostream>

namespace mcl::tools {

using detect::ObservationSet;

int for_each_image(const ParsedArgs& args, int imread_flags,
                   const std::function<ObservationSet(const cv::Mat&)>& detect,
                   const std::function<void(const ObservationSet&, nlohmann::json&)>& extra) {
  if (args.positional().empty()) throw UsageError("give at least one IMAGE");
  int status = 0;
  for (const auto& path : args.positional()) {
    nlohmann::json out;
    const cv::Mat image = cv::imread(path, imread_flags);
    if (image.empty()) {
      out = {{"image", path}, {"ok", false}, {"error", "cannot read image '" + path + "' (missing or not an image)"}};
      status = 1;
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const ObservationSet set = detect(image);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      out = set;
      out["image"] = path;
      out["ok"] = true;
      out["time_ms"] = ms;
      if (extra) extra(set, out);
      if (args.has("draw")) {
        cv::Mat canvas = image.channels() == 3 ? image.clone() : cv::Mat();
        if (canvas.empty()) cv::cvtColor(image, canvas, cv::COLOR_GRAY2BGR);
        mcl::detect::draw_observations(canvas, set);
        const auto file =
            std::filesystem::path(args.get("draw")) / (std::filesystem::path(path).stem().string() + "_detections.png");
        if (!cv::imwrite(file.string(), canvas)) throw std::runtime_error("cannot write " + file.string());
        out["drawn"] = file.string();
      }
    }
    if (args.json())
      std::cout << out.dump() << std::endl;
    else
      mcl::tools::emit(args, out);
  }
  return status;
}

}  // namespace mcl::tools
