#include "multicam_localization/detect/observation.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mcl::detect {

void to_json(nlohmann::json& j, const Observation& o) {
  nlohmann::json corners = nlohmann::json::array();
  for (const auto& c : o.corners) corners.push_back({c.x(), c.y()});
  j = {{"label", o.label},
       {"class_name", o.class_name},
       {"x_px", o.pixel.x()},
       {"y_px", o.pixel.y()},
       {"covariance_px2",
        {o.covariance_px2(0, 0), o.covariance_px2(0, 1), o.covariance_px2(1, 0), o.covariance_px2(1, 1)}},
       {"corners_px", corners},
       {"score", o.score},
       {"area_px2", o.area_px2},
       {"exposure_offset_s", o.exposure_offset_s}};
}

void from_json(const nlohmann::json& j, Observation& o) {
  o = Observation{};
  o.label = j.value("label", 0);
  o.class_name = j.value("class_name", std::string());
  o.pixel = {j.at("x_px").get<double>(), j.at("y_px").get<double>()};
  if (j.contains("covariance_px2")) {
    const auto& c = j.at("covariance_px2");
    if (!c.is_array() || c.size() != 4)
      throw nlohmann::json::other_error::create(501, "covariance_px2 must have 4 numbers", &j);
    o.covariance_px2 << c[0].get<double>(), c[1].get<double>(), c[2].get<double>(), c[3].get<double>();
  }
  if (j.contains("corners_px")) {
    for (const auto& c : j.at("corners_px")) o.corners.emplace_back(c.at(0).get<double>(), c.at(1).get<double>());
  }
  o.score = j.value("score", 0.0);
  o.area_px2 = j.value("area_px2", 0.0);
  o.exposure_offset_s = j.value("exposure_offset_s", 0.0);
}

void to_json(nlohmann::json& j, const ObservationSet& s) {
  j = {{"camera_name", s.camera_name},   {"frame_id", s.frame_id},         {"stamp_s", s.stamp_s},
       {"image_width", s.image_width},   {"image_height", s.image_height}, {"detector", s.detector},
       {"observations", s.observations}, {"board_cols", s.board_cols},     {"board_rows", s.board_rows}};
}

void from_json(const nlohmann::json& j, ObservationSet& s) {
  s = ObservationSet{};
  s.camera_name = j.value("camera_name", std::string());
  s.frame_id = j.value("frame_id", std::string());
  s.stamp_s = j.value("stamp_s", 0.0);
  s.image_width = j.value("image_width", 0);
  s.image_height = j.value("image_height", 0);
  s.detector = j.value("detector", std::string());
  if (j.contains("observations")) s.observations = j.at("observations").get<std::vector<Observation>>();
  s.board_cols = j.value("board_cols", 0);
  s.board_rows = j.value("board_rows", 0);
}

void set_rolling_shutter_offsets(ObservationSet& set, double readout_s) {
  if (!(readout_s >= 0) || !std::isfinite(readout_s))
    throw std::invalid_argument("rolling shutter: readout_s must be >= 0");
  if (readout_s > 0 && set.image_height <= 0)
    throw std::invalid_argument("rolling shutter: the observation set needs its image_height");
  for (auto& o : set.observations)
    o.exposure_offset_s = readout_s > 0 ? std::clamp(o.pixel.y(), 0.0, static_cast<double>(set.image_height)) /
                                              set.image_height * readout_s
                                        : 0.0;
}

}  // namespace mcl::detect
