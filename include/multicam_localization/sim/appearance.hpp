// How the simulated lab looks over time, beyond its geometry: per-camera exposure and white
// balance with slow auto-exposure drift, the room's light level (a light switched, a daylight
// ramp), a specular highlight on the marker, objects wearing the marker's colour (static, and a
// person walking about), people walking close past cameras (occluders), and rolling-shutter
// readout. Every value is a pure function of (config, seed, camera, time).
//
// Presets: `clean` (none of it: the lab as it rendered before) and `lab` (all of it, sized as a
// real lab: see appearance_for_preset).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace mcl::sim {

struct LabParams;

enum class AppearancePreset { kClean, kLab };
AppearancePreset appearance_preset_from_name(const std::string& name);  // "clean" | "lab"; throws std::invalid_argument
std::string name_of(AppearancePreset preset);

// An upright cylinder on the floor, optionally with a band of another colour (a jacket) between
// band_lo_m and band_hi_m above the floor.
struct Cylinder {
  Eigen::Vector2d centre_m{0.0, 0.0};
  double radius_m = 0.2;
  double height_m = 1.75;
  Eigen::Vector3d bgr{90.0, 90.0, 95.0};
  Eigen::Vector3d band_bgr{0.0, 0.0, 0.0};
  double band_lo_m = 0.0, band_hi_m = 0.0;  // band_hi_m <= band_lo_m: no band
  /// The colour (BGR) at height z (m above the floor): band_bgr in [band_lo_m, band_hi_m), else bgr.
  Eigen::Vector3d colour_at(double z) const { return z >= band_lo_m && z < band_hi_m ? band_bgr : bgr; }
};

// A cylinder walking from `from_m` to `to_m` at speed_mps, starting at start_s. With `back_and_forth`
// it turns at each end for ever; otherwise it walks once and is gone (outside [start_s, end]).
struct Walker {
  Cylinder body;
  Eigen::Vector2d from_m{0.0, 0.0}, to_m{1.0, 0.0};
  double speed_mps = 1.0;
  double start_s = 0.0;
  bool back_and_forth = true;
  bool occluder = false;  // walks close past a camera (counted as an occluder in the truth)
  // Position at time t; false when it is not in the room.
  bool position(double t, Eigen::Vector2d& p) const;
};

struct AppearanceParams {
  AppearancePreset preset = AppearancePreset::kClean;
  // Per camera, drawn from the lab's seed: gain exp(N(0, exposure_gain_sd)), white balance of the
  // blue and red channels exp(N(0, white_balance_sd)) each (green: 1).
  double exposure_gain_sd = 0.0;
  double white_balance_sd = 0.0;
  // Slow auto-exposure drift: gain x (1 + amplitude sin(2 pi t / period + phase)), period and phase per camera.
  double ae_drift_amplitude = 0.0;
  double ae_drift_period_s = 45.0;
  // Auto-exposure compensates this fraction (in log) of a light change, lagging with this time constant.
  double ae_compensation = 0.0;
  double ae_time_constant_s = 3.0;
  // Room light: level 1 at t = 0, x light_step_factor from light_step_s on (a light switched; <= 0:
  // none), x (1 + daylight_ramp_per_s t) (window light), clamped to [0.2, 2].
  double light_step_s = -1.0;
  double light_step_factor = 1.0;
  double daylight_ramp_per_s = 0.0;
  // Phong highlight on the marker sphere: + specular x 255 x max(0, r.v)^shininess, in every channel.
  double specular = 0.0;
  double shininess = 30.0;
  std::vector<Cylinder> distractors;  // static
  std::vector<Walker> walkers;        // moving: a person wearing the marker's colour, occluders
  // Rolling shutter: row v of a frame stamped (exposed) at t is exposed at t + v / height x readout.
  double rolling_shutter_readout_s = 0.0;

  /// False for the clean preset (none of the effects above).
  bool enabled() const { return preset != AppearancePreset::kClean; }
  std::string validate() const;  // empty when usable
};

// The preset for `lab` (its cameras, floor, robot and marker colour size and place the objects).
AppearanceParams appearance_for_preset(AppearancePreset preset, const LabParams& lab);

// The lab preset's parts, by name, for an ablation (which part costs how much): "exposure" (per-camera
// gains, white balance, drift, auto-exposure), "light" (the switched light and the daylight ramp),
// "specular", "distractors" (the static objects), "person" (the walker in the marker's colour),
// "occluders" (the people walking past cameras) and "rolling-shutter".
const std::vector<std::string>& appearance_part_names();
// Removes each named part from `a`. Throws std::invalid_argument naming an unknown one and the valid names.
void remove_appearance_parts(AppearanceParams& a, const std::vector<std::string>& parts);

// The room's light level at t (1 at t = 0).
double light_level(const AppearanceParams& a, double t);
// Per-channel (B, G, R) factor the camera applies to the scene's radiance at t: its fixed gain and
// white balance, its drift, the light level, and its auto-exposure's lagging compensation.
Eigen::Vector3d camera_gain_bgr(const AppearanceParams& a, int camera, double t, uint64_t seed);
// Exposure time of row `row` of a frame exposed at stamp_s.
inline double row_exposure_time(const AppearanceParams& a, double stamp_s, double row, int height) {
  return stamp_s + (height > 0 ? row / height : 0.0) * a.rolling_shutter_readout_s;
}

// First hit (ray parameter s, p = o + s d, > 0) of an upright cylinder, side or top; false if none.
// `z` receives the hit's height, `n` its normal.
bool intersect_cylinder(const Cylinder& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& s, double& z,
                        Eigen::Vector3d& n);

}  // namespace mcl::sim
