// What a detector found in one image: the core twin of msg/Observations (see msg/Observation.msg
// for the meaning of each field). Detectors produce it, the triangulator and calibrators consume it,
// mcloc reads and writes it as JSON.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <string>
#include <vector>

namespace mcl::detect {

struct Observation {
  int label = 0;                                             // colour class index, tag id, or corner index
  std::string class_name;                                    // "orange", "tag36h11", "checkerboard", ...
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();           // full-resolution pixels
  Eigen::Matrix2d covariance_px2 = Eigen::Matrix2d::Zero();  // zero = unknown
  std::vector<Eigen::Vector2d> corners;                      // optional corner set
  double score = 0.0;
  double area_px2 = 0.0;
  // When this observation's pixels were exposed, after the image's stamp (s): with a rolling
  // shutter, row y of an image read out in readout_s is exposed y / height x readout_s after row 0
  // (see set_rolling_shutter_offsets). 0 for a global shutter.
  double exposure_offset_s = 0.0;
};

struct ObservationSet {
  double stamp_s = 0.0;  // image stamp, seconds
  std::string frame_id;  // camera optical frame
  std::string camera_name;
  int image_width = 0;
  int image_height = 0;
  std::string detector;  // "blob", "checkerboard", "apriltag"
  std::vector<Observation> observations;
  int board_cols = 0;  // checkerboard only
  int board_rows = 0;
};

// Sets every observation's exposure_offset_s from its row (pixel.y(), clamped to the image) for a
// rolling shutter that reads the image out top to bottom in readout_s (a Pi camera: ~0.03 s at
// 1280x720). Throws std::invalid_argument for readout_s < 0 or an image_height <= 0 with readout_s > 0.
void set_rolling_shutter_offsets(ObservationSet& set, double readout_s);
// The exposure time of `o`, an observation of `set`: set.stamp_s + o.exposure_offset_s. The
// estimator should predict the marker at this instant, not at the image's stamp.
inline double exposure_time_s(const ObservationSet& set, const Observation& o) {
  return set.stamp_s + o.exposure_offset_s;
}

// JSON form used by mcloc (--json output of detect-*, input of triangulate):
// {"camera_name", "frame_id", "stamp_s", "image_width", "image_height", "detector",
//  "observations": [{"label", "class_name", "x_px", "y_px", "covariance_px2": [4], "corners_px":
//  [[x, y], ...], "score", "area_px2", "exposure_offset_s"}], "board_cols", "board_rows"}
void to_json(nlohmann::json& j, const Observation& o);
void from_json(const nlohmann::json& j, Observation& o);
void to_json(nlohmann::json& j, const ObservationSet& s);
void from_json(const nlohmann::json& j, ObservationSet& s);

}  // namespace mcl::detect
