#include "multicam_localization/sim/appearance.hpp"

#include "multicam_localization/sim/lab_params.hpp"
#include "sim_random.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mcl::sim {

AppearancePreset appearance_preset_from_name(const std::string& name) {
  if (name == "clean") return AppearancePreset::kClean;
  if (name == "lab") return AppearancePreset::kLab;
  throw std::invalid_argument("unknown appearance '" + name + "': use clean or lab");
}

std::string name_of(AppearancePreset preset) { return preset == AppearancePreset::kLab ? "lab" : "clean"; }

bool Walker::position(double t, Eigen::Vector2d& p) const {
  const double length = (to_m - from_m).norm();
  if (t < start_s || length <= 0 || speed_mps <= 0) return false;
  double walked = (t - start_s) * speed_mps;
  if (!back_and_forth && walked > length) return false;
  walked = std::fmod(walked, 2 * length);
  if (walked > length) walked = 2 * length - walked;
  p = from_m + (to_m - from_m) * (walked / length);
  return true;
}

std::string AppearanceParams::validate() const {
  std::ostringstream err;
  if (!(exposure_gain_sd >= 0 && white_balance_sd >= 0 && ae_drift_amplitude >= 0 && ae_drift_amplitude < 1))
    err << "appearance: exposure_gain_sd, white_balance_sd >= 0 and ae_drift_amplitude in [0, 1); ";
  if (!(ae_drift_period_s > 0 && ae_time_constant_s > 0 && ae_compensation >= 0 && ae_compensation <= 1))
    err << "appearance: ae_drift_period_s, ae_time_constant_s > 0 and ae_compensation in [0, 1]; ";
  if (!(light_step_factor > 0) || !std::isfinite(daylight_ramp_per_s)) err << "appearance: light_step_factor > 0; ";
  if (!(specular >= 0 && shininess > 0)) err << "appearance: specular >= 0, shininess > 0; ";
  if (!(rolling_shutter_readout_s >= 0 && rolling_shutter_readout_s < 1))
    err << "appearance: rolling_shutter_readout_s in [0, 1) s; ";
  for (const auto& c : distractors)
    if (!(c.radius_m > 0 && c.height_m > 0)) err << "appearance: a distractor needs radius_m, height_m > 0; ";
  for (const auto& w : walkers)
    if (!(w.body.radius_m > 0 && w.body.height_m > 0 && w.speed_mps > 0))
      err << "appearance: a walker needs radius_m, height_m, speed_mps > 0; ";
  return err.str();
}

const std::vector<std::string>& appearance_part_names() {
  static const std::vector<std::string> names = {"exposure", "light",     "specular",       "distractors",
                                                 "person",   "occluders", "rolling-shutter"};
  return names;
}

void remove_appearance_parts(AppearanceParams& a, const std::vector<std::string>& parts) {
  const auto& valid = appearance_part_names();
  for (const auto& p : parts) {
    if (std::find(valid.begin(), valid.end(), p) != valid.end()) continue;
    std::string list;
    for (const auto& v : valid) list += (list.empty() ? "" : ", ") + v;
    throw std::invalid_argument("unknown appearance part '" + p + "' (valid: " + list + ")");
  }
  auto has = [&](const char* name) { return std::find(parts.begin(), parts.end(), name) != parts.end(); };
  if (has("exposure")) {
    a.exposure_gain_sd = a.white_balance_sd = a.ae_drift_amplitude = a.ae_compensation = 0.0;
  }
  if (has("light")) {
    a.light_step_s = -1.0;
    a.light_step_factor = 1.0;
    a.daylight_ramp_per_s = 0.0;
  }
  if (has("specular")) a.specular = 0.0;
  if (has("distractors")) a.distractors.clear();
  const bool person = has("person"), occluders = has("occluders");
  a.walkers.erase(std::remove_if(a.walkers.begin(), a.walkers.end(),
                                 [&](const Walker& w) { return w.occluder ? occluders : person; }),
                  a.walkers.end());
  if (has("rolling-shutter")) a.rolling_shutter_readout_s = 0.0;
}

namespace {

// Static objects of the marker's colour near the walls: a waste bin and a tall tube on a shelf,
// the tube's top at the marker's height.
std::vector<Cylinder> marker_coloured_distractors(const LabParams& lab) {
  const Eigen::Vector3d marker = lab.robot.marker_bgr;
  const Eigen::Vector2d c = lab.floor_centre();
  const Eigen::Vector2d half = lab.floor_size_m / 2.0;
  Cylinder bin;
  bin.centre_m = c + Eigen::Vector2d(half.x() - 0.35, 0.6);
  bin.radius_m = 0.15;
  bin.height_m = 0.45;
  bin.bgr = marker;
  Cylinder tube;
  tube.centre_m = c + Eigen::Vector2d(-0.7, half.y() - 0.25);
  tube.radius_m = 0.05;
  tube.height_m = lab.robot.marker_height_m() + 0.05;
  tube.bgr = Eigen::Vector3d(120, 120, 125);
  tube.band_bgr = marker;
  tube.band_lo_m = lab.robot.marker_height_m() - 0.10;
  tube.band_hi_m = lab.robot.marker_height_m() + 0.05;
  return {bin, tube};
}

// A person in a jacket of the marker's colour walking across the room, through the robot's loop.
Walker marker_coloured_person(const LabParams& lab) {
  const Eigen::Vector3d marker = lab.robot.marker_bgr;
  const Eigen::Vector2d c = lab.floor_centre();
  const Eigen::Vector2d half = lab.floor_size_m / 2.0;
  Walker person;
  person.body.radius_m = 0.20;
  person.body.height_m = 1.75;
  person.body.bgr = Eigen::Vector3d(70, 60, 60);
  person.body.band_bgr = marker;
  person.body.band_lo_m = 0.95;
  person.body.band_hi_m = 1.50;
  person.from_m = c + Eigen::Vector2d(-half.x() + 0.6, -0.3);
  person.to_m = c + Eigen::Vector2d(half.x() - 0.6, 0.4);
  person.speed_mps = 0.8;
  person.start_s = 0.0;
  return person;
}

// People walking past two cameras, one pass each, 2 m in front of it: between it and the robot's
// loop, where a 1.85 m person hides a marker at 1.65 m from a camera 2 m up.
std::vector<Walker> camera_occluders(const LabParams& lab) {
  std::vector<Walker> walkers;
  const size_t n_cam = lab.cameras.size();
  for (size_t k = 0; k < n_cam && k < 2; ++k) {
    const auto& cam = lab.cameras[k * 2 % n_cam];
    Eigen::Vector2d pos(cam.position_m.x(), cam.position_m.y());
    Eigen::Vector2d towards = (Eigen::Vector2d(cam.look_at_m.x(), cam.look_at_m.y()) - pos).normalized();
    const Eigen::Vector2d across(-towards.y(), towards.x());
    Walker w;
    w.occluder = true;
    w.body.radius_m = 0.25;  // shoulders
    w.body.height_m = 1.85;
    w.body.bgr = Eigen::Vector3d(60 + 30 * k, 55, 50);
    const Eigen::Vector2d mid = pos + 2.0 * towards;
    w.from_m = mid - 2.0 * across;
    w.to_m = mid + 2.0 * across;
    w.speed_mps = 0.4;  // strolling, looking at the robot
    w.start_s = 8.0 + 25.0 * k;
    w.back_and_forth = false;
    walkers.push_back(w);
  }
  return walkers;
}

}  // namespace

AppearanceParams appearance_for_preset(AppearancePreset preset, const LabParams& lab) {
  AppearanceParams a;
  a.preset = preset;
  if (preset == AppearancePreset::kClean) return a;
  // Cameras: Pi cameras with auto-exposure and auto white balance, each settled a bit differently.
  a.exposure_gain_sd = 0.12;
  a.white_balance_sd = 0.06;
  a.ae_drift_amplitude = 0.05;
  a.ae_drift_period_s = 45.0;
  a.ae_compensation = 0.7;
  a.ae_time_constant_s = 3.0;
  // A ceiling light switched off at 20 s (the room keeps 60 % of its light) and window light rising
  // 10 % a minute.
  a.light_step_s = 20.0;
  a.light_step_factor = 0.6;
  a.daylight_ramp_per_s = 0.10 / 60.0;
  // A glossy plastic ball.
  a.specular = 0.5;
  a.shininess = 30.0;
  a.rolling_shutter_readout_s = 0.030;
  a.distractors = marker_coloured_distractors(lab);
  a.walkers.push_back(marker_coloured_person(lab));
  for (const Walker& w : camera_occluders(lab)) a.walkers.push_back(w);
  return a;
}

double light_level(const AppearanceParams& a, double t) {
  double level = 1.0 + a.daylight_ramp_per_s * t;
  if (a.light_step_s > 0 && t >= a.light_step_s) level *= a.light_step_factor;
  return std::clamp(level, 0.2, 2.0);
}

namespace {

// The light level the auto-exposure has adapted to: light_level through a first-order lag (the
// ramp is slow enough to pass unlagged).
double adapted_level(const AppearanceParams& a, double t) {
  double level = 1.0 + a.daylight_ramp_per_s * t;
  if (a.light_step_s > 0 && t >= a.light_step_s)
    level *= a.light_step_factor + (1 - a.light_step_factor) * std::exp(-(t - a.light_step_s) / a.ae_time_constant_s);
  return std::clamp(level, 0.2, 2.0);
}

}  // namespace

Eigen::Vector3d camera_gain_bgr(const AppearanceParams& a, int camera, double t, uint64_t seed) {
  if (!a.enabled()) return Eigen::Vector3d::Ones();
  const auto cam = static_cast<uint64_t>(camera);
  const double gain = std::exp(a.exposure_gain_sd * detail::gaussian(seed, 0xa1u, cam, 0));
  const double wb_b = std::exp(a.white_balance_sd * detail::gaussian(seed, 0xa1u, cam, 1));
  const double wb_r = std::exp(a.white_balance_sd * detail::gaussian(seed, 0xa1u, cam, 2));
  const double period = a.ae_drift_period_s * (0.7 + 0.6 * detail::uniform01(detail::hash(seed, 0xa2u, cam, 0)));
  const double phase = 2 * M_PI * detail::uniform01(detail::hash(seed, 0xa2u, cam, 1));
  const double drift = 1.0 + a.ae_drift_amplitude * std::sin(2 * M_PI * t / period + phase);
  const double exposure = light_level(a, t) * std::pow(adapted_level(a, t), -a.ae_compensation);
  const double g = gain * drift * exposure;
  return Eigen::Vector3d(g * wb_b, g, g * wb_r);
}

bool intersect_cylinder(const Cylinder& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& s, double& z,
                        Eigen::Vector3d& n) {
  const double ox = o.x() - c.centre_m.x(), oy = o.y() - c.centre_m.y();
  double best = std::numeric_limits<double>::infinity();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-18) {
    const double b = 2 * (ox * d.x() + oy * d.y()), cc = ox * ox + oy * oy - c.radius_m * c.radius_m;
    const double disc = b * b - 4 * a * cc;
    if (disc >= 0) {
      const double sh = (-b - std::sqrt(disc)) / (2 * a);
      const double zh = o.z() + sh * d.z();
      if (sh > 1e-9 && zh >= 0 && zh <= c.height_m) {
        best = sh;
        z = zh;
        n = Eigen::Vector3d(ox + sh * d.x(), oy + sh * d.y(), 0) / c.radius_m;
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {  // top disc
    const double st = (c.height_m - o.z()) / d.z();
    const double x = ox + st * d.x(), y = oy + st * d.y();
    if (st > 1e-9 && st < best && x * x + y * y <= c.radius_m * c.radius_m) {
      best = st;
      z = c.height_m;
      n = Eigen::Vector3d::UnitZ();
    }
  }
  if (!std::isfinite(best)) return false;
  s = best;
  return true;
}

}  // namespace mcl::sim
