// mcloc learn-colour: learns a colour class (HSV bounds) from the pixels of a region of interest
// around the marker in one image, tightened against negative images (the room without it), and
// writes it into a blob_classes.yaml (atomically; the previous file kept as .bak), replacing the
// class of the same name and keeping the others.
#include "command.hpp"

#include "multicam_localization/detect/colour_model.hpp"

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <sstream>

namespace {

using mcl::tools::ParsedArgs;
using mcl::tools::UsageError;

cv::Rect parse_rect(const std::string& text) {
  std::istringstream in(text);
  int v[4];
  char sep;
  if (!(in >> v[0] >> sep >> v[1] >> sep >> v[2] >> sep >> v[3]) || v[2] <= 0 || v[3] <= 0)
    throw UsageError("--roi expects x,y,width,height (pixels, width and height > 0), got '" + text + "'");
  return {v[0], v[1], v[2], v[3]};
}

cv::Mat read_bgr(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty()) throw std::runtime_error("cannot read image '" + path + "' (missing or not an image)");
  return img;
}

int run_learn_colour(const ParsedArgs& args) {
  const cv::Mat image = read_bgr(args.require("image"));
  const cv::Rect roi = parse_rect(args.require("roi"));
  std::vector<cv::Mat> negatives;
  for (const auto& n : args.get_all("negatives")) negatives.push_back(read_bgr(n));
  const std::string name = args.get("name", "head");
  const std::string out = args.get("out", "");
  // The class keeps its label and per-class options when it replaces one of the same name.
  std::vector<mcl::detect::ColourClass> classes;
  if (!out.empty() && std::filesystem::exists(out)) classes = mcl::detect::read_colour_classes_file(out);
  int label = static_cast<int>(args.get_int("label", -1));
  for (const auto& c : classes)
    if (c.class_name == name && label < 0) label = c.label;
  if (label < 0) {
    label = 0;
    for (const auto& c : classes) label = std::max(label, c.label + 1);
  }
  mcl::detect::LearnedColour learned;
  try {
    learned = mcl::detect::learn_colour_class(image, roi, negatives, name, label);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  nlohmann::json result = {{"class_name", name},
                           {"label", label},
                           {"hue_min", learned.colour.hue_min},
                           {"hue_max", learned.colour.hue_max},
                           {"sat_min", learned.colour.sat_min},
                           {"sat_max", learned.colour.sat_max},
                           {"val_min", learned.colour.val_min},
                           {"val_max", learned.colour.val_max},
                           {"sample_pixels", learned.sample_pixels},
                           {"sample_recall", learned.sample_recall},
                           {"negative_pixels", learned.negative_pixels},
                           {"negative_fraction", learned.negative_fraction}};
  if (!learned.warning.empty()) result["warning"] = learned.warning;
  if (!out.empty()) {
    bool replaced = false;
    for (auto& c : classes)
      if (c.class_name == name) {
        learned.colour.circularity_min = c.circularity_min;
        learned.colour.min_area_px2 = c.min_area_px2;
        c = learned.colour;
        replaced = true;
      }
    if (!replaced) classes.push_back(learned.colour);
    mcl::detect::write_colour_classes_file(out, classes);
    result["written"] = out;
    result["replaced"] = replaced;
  }
  mcl::tools::emit(args, result);
  return 0;
}

MCLOC_COMMAND(
    {"learn-colour",
     "learn a colour class (HSV bounds) from a region around the marker, optionally against negatives",
     "--image IMG --roi x,y,w,h [--negatives IMG...] [--name head] [--label N] [--out blob_classes.yaml] [--json]",
     {{"image", "IMG", "an image showing the marker"},
      {"roi", "x,y,w,h", "a box around the marker (pixels); background inside it is left out by hue"},
      {"negatives", "IMG", "images without the marker: the class is tightened while their pixels pass", true},
      {"name", "NAME", "class_name (default head, the robot's marker)"},
      {"label", "N", "label (default: the replaced class's, else the next free one)"},
      {"out", "FILE", "write the class into this blob_classes.yaml (atomic, previous as .bak; other classes kept)"}},
     run_learn_colour});

}  // namespace
