// mcloc evaluate: the localization on the simulated default lab, offline (render -> JPEG -> decode
// -> blob detection -> triangulation with the true calibration), summarized against the truth and
// the Cramer-Rao bound.
#include "command.hpp"
#include "fusion_on_lab.hpp"
#include "lab_args.hpp"
#include "motion_files.hpp"

#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/motion/camera_observation.hpp"
#include "multicam_localization/sim/evaluation.hpp"
#include "multicam_localization/sim/timed_evaluation.hpp"

namespace {

// The lab (default appearance `lab`, the evaluation's frame rate, the lab options) and the
// evaluation's frames from the command line. Throws UsageError naming a bad option.
mcl::sim::LabParams evaluation_lab(const mcl::tools::ParsedArgs& args, mcl::sim::EvaluationOptions& options) {
  mcl::sim::LabParams config = mcl::tools::default_lab_from_args(args);
  // A lab that looks like a lab unless --appearance clean: light, exposure, distractors, occluders,
  // rolling shutter (docs/lab-appearance.md).
  config.set_appearance(mcl::sim::AppearancePreset::kLab);
  const long quality = args.get_int("jpeg-quality", config.render.jpeg_quality);
  if (quality < 1 || quality > 100) throw mcl::tools::UsageError("--jpeg-quality must be 1..100");
  config.render.jpeg_quality = static_cast<int>(quality);
  options.frames = static_cast<int>(args.get_int("frames", 100));
  if (options.frames <= 0) throw mcl::tools::UsageError("--frames must be > 0");
  options.frame_period_s = args.get_double("period-s", options.frame_period_s);
  options.start_s = args.get_double("start-s", 0.0);
  options.sphere_correction = !args.flag("no-sphere-correction");
  if (!(options.frame_period_s > 0.0)) throw mcl::tools::UsageError("--period-s must be > 0");
  // The lab's timing (config.timing, config.camera_timing once the Lab resolves it), path speed and
  // one-camera stretch; the cameras' nominal rate is the evaluation's frame rate.
  config.fps = 1.0 / options.frame_period_s;
  mcl::tools::apply_lab_args(args, config);
  config.robot.wheel_slip_sigma = args.get_double("wheel-slip-sigma", config.robot.wheel_slip_sigma);
  if (!(config.robot.wheel_slip_sigma >= 0.0 && config.robot.wheel_slip_sigma < 0.1))
    throw mcl::tools::UsageError("--wheel-slip-sigma must be in [0, 0.1)");
  return config;
}

void write_true_rig(const std::string& path, const mcl::sim::Lab& lab) {
  std::vector<mcl::geometry::RigCamera> rig;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    mcl::geometry::RigCamera rc;
    rc.calibration = lab.calibration(c);
    rc.view.name = lab.camera_name(c);
    rc.view.camera = rc.calibration.pinhole();
    rc.view.T_map_camera = lab.T_map_camera(c);
    rc.frame_id = rc.view.name + "_optical";
    rig.push_back(rc);
  }
  mcl::geometry::write_camera_rig_file(path, rig);
}

// The localizer's options for a free-running run (the filter's noise model, its start, the camera
// poses it is given). Throws UsageError naming a bad option.
mcl::sim::TimedEvaluationOptions timed_options(const mcl::tools::ParsedArgs& args,
                                               const mcl::sim::EvaluationOptions& options, const mcl::sim::Lab& lab) {
  mcl::sim::TimedEvaluationOptions timed;
  timed.start_s = options.start_s;
  timed.duration_s = options.frames * options.frame_period_s;
  timed.sphere_correction = options.sphere_correction;
  timed.timing_seed = lab.seed();
  timed.receipt_latency_s = args.get_double("receipt-latency-s", 0.0);
  timed.tick_stall_probability = args.get_double("tick-stall-probability", timed.tick_stall_probability);
  if (!(timed.tick_stall_probability >= 0.0 && timed.tick_stall_probability < 1.0))
    throw mcl::tools::UsageError("--tick-stall-probability must be in [0, 1)");
  timed.rolling_shutter_compensation = !args.flag("no-rolling-shutter-compensation");
  timed.estimate_wheel_scale = !args.flag("no-wheel-scale");
  timed.adapt_pixel_noise = args.flag("adapt-pixel-noise");
  timed.time_offset_hold_s = args.get_double("time-offset-hold-s", timed.time_offset_hold_s);
  timed.initialize_from_truth = !args.flag("start-from-cameras");
  if (args.has("camera-poses"))
    for (const auto& cam : mcl::geometry::read_camera_rig_file(args.get("camera-poses", "")))
      timed.estimator_camera_poses[cam.view.name] = cam.view.T_map_camera;
  if (args.has("time-offsets")) {
    const std::string path = args.get("time-offsets", "");
    try {
      timed.estimator_time_offsets = mcl::motion::parse_time_offsets_yaml(mcl::tools::read_text_file(path));
    } catch (const std::exception& e) {  // unreadable (names the file) or malformed
      throw mcl::tools::UsageError("--time-offsets " + path + ": " + e.what());
    }
  }
  timed.random_slip_variance_m2_per_m =
      args.get_double("filter-random-slip-variance", timed.random_slip_variance_m2_per_m);
  timed.scale_random_walk_per_sqrt_m = args.get_double("filter-scale-random-walk", timed.scale_random_walk_per_sqrt_m);
  if (!(timed.random_slip_variance_m2_per_m >= 0.0 && timed.random_slip_variance_m2_per_m < 1.0))
    throw mcl::tools::UsageError("--filter-random-slip-variance must be in [0, 1) m^2/m");
  if (!(timed.scale_random_walk_per_sqrt_m >= 0.0 && timed.scale_random_walk_per_sqrt_m <= 0.5))
    throw mcl::tools::UsageError("--filter-scale-random-walk must be in [0, 0.5] per sqrt(m)");
  timed.slip_variance_m2_per_m = args.get_double("filter-slip-variance", timed.slip_variance_m2_per_m);
  if (!(timed.slip_variance_m2_per_m > 0.0 && timed.slip_variance_m2_per_m < 1.0))
    throw mcl::tools::UsageError("--filter-slip-variance must be in (0, 1) m^2/m");
  if (!(timed.receipt_latency_s >= 0.0 && timed.receipt_latency_s < 1.0))
    throw mcl::tools::UsageError("--receipt-latency-s must be in [0, 1)");
  return timed;
}

// Every camera on its own clock: there is no common instant to triangulate at, so the summary is
// the localizer's (per-camera projection updates with the wheel odometry) beside the former
// triangulate-then-fuse pipeline's, on the same frames.
int run_free_running(const mcl::tools::ParsedArgs& args, const mcl::sim::Lab& lab,
                     const mcl::sim::EvaluationOptions& options) {
  const mcl::sim::TimedEvaluationOptions timed = timed_options(args, options, lab);
  const auto timed_frames = mcl::sim::observe_timed(lab, lab.camera_timing(), timed);
  std::vector<mcl::motion::EvaluatedSample> track;
  nlohmann::json summary = mcl::sim::evaluate_timed(lab, lab.camera_timing(), timed_frames, timed,
                                                    args.has("trajectory") ? &track : nullptr);
  if (args.has("trajectory")) mcl::tools::write_trajectory_csv(args.get("trajectory"), track);
  summary["timing"] = mcl::sim::name_of(lab.config().timing);
  summary["frames_per_camera"] = options.frames;
  summary["path_speed_mps"] = lab.config().path_speed_mps();
  summary["wheel_slip_sigma"] = lab.config().robot.wheel_slip_sigma;
  summary["tick_noise"] = lab.config().robot.tick_noise;
  const bool ok = summary["fused_rms_m"].is_number();
  summary["ok"] = ok;
  if (!ok) summary["error"] = "no camera observation reached the filter: check that the cameras see the marker";
  mcl::tools::emit(args, summary);
  return ok ? 0 : 1;
}

// One trigger: each instant's views triangulated, then (--fusion) the fixes fused with the wheel ticks.
int run_synchronized(const mcl::tools::ParsedArgs& args, const mcl::sim::Lab& lab,
                     const mcl::sim::EvaluationOptions& options) {
  const auto frames = mcl::sim::run_evaluation(lab, options);
  nlohmann::json summary = mcl::sim::summarize_evaluation(lab, frames, options);
  summary["timing"] = mcl::sim::name_of(lab.config().timing);
  summary["path_speed_mps"] = lab.config().path_speed_mps();
  summary["wheel_slip_sigma"] = lab.config().robot.wheel_slip_sigma;
  summary["tick_noise"] = lab.config().robot.tick_noise;
  if (args.flag("fusion") && summary.at("ok").get<bool>()) {
    // The same run with the lab's wheel ticks, odometry and the fusion EKF (motion module).
    std::vector<mcl::motion::FixRecord> fixes;
    for (const auto& f : frames)
      if (f.fix.ok) fixes.push_back({f.t_s, f.t_s, f.fix.position_map, f.fix.covariance_m2});
    mcl::tools::LabFusionOptions fusion;
    fusion.latency_s = args.get_double("fusion-latency", fusion.latency_s);
    if (!(fusion.latency_s >= 0.0)) throw mcl::tools::UsageError("--fusion-latency must be >= 0");
    const double t_end = options.start_s + (options.frames - 1) * options.frame_period_s;
    const auto ev = mcl::tools::evaluate_fusion_on_lab(lab, fixes, options.start_s, t_end, fusion);
    summary["fusion"] = mcl::tools::fusion_evaluation_json(ev);
    for (const char* key : {"fused_rms_m", "vision_rms_m", "odometry_rms_m", "nees_mean"})
      summary[key] = summary["fusion"][key];
  }
  const bool ok = summary.at("ok").get<bool>();
  if (!ok) summary["error"] = "no frame gave a fix: check that at least 2 cameras see the marker";
  mcl::tools::emit(args, summary);
  return ok ? 0 : 1;
}

int run_evaluate(const mcl::tools::ParsedArgs& args) {
  mcl::sim::EvaluationOptions options;
  const mcl::sim::Lab lab(evaluation_lab(args, options), static_cast<uint64_t>(args.get_int("seed", 1)));
  if (args.has("write-cameras")) write_true_rig(args.get("write-cameras"), lab);
  if (lab.config().timing != mcl::sim::TimingPreset::kSynchronized) return run_free_running(args, lab, options);
  return run_synchronized(args, lab, options);
}

// Kept long: the command's option table, one entry per option; splitting it would only scatter the list.
MCLOC_COMMAND(
    {"evaluate", "localization error of the simulated default lab vs truth and the Cramer-Rao bound (no ROS)",
     std::string("[--frames N] [--seed S] [--jpeg-quality Q] [--no-sphere-correction] [--write-cameras cams.yaml] "
                 "[--fusion] ") +
         mcl::tools::kLabArgsUsage + " [--json]",
     mcl::tools::with_lab_args(
         {{"frames", "N", "frames to evaluate (per camera; default 100, 10 per simulated second)"},
          {"tick-stall-probability", "P",
           "free-running timing: the wheel driver stalls for 2-6 periods with this probability per period, "
           "then sends its backlog 0.1 ms apart, as sim_lab's timer on a loaded host (default 0: steady)"},
          {"receipt-latency-s", "S",
           "free-running timing: mjpeg_camera's ~latency_s, subtracted from the receipt "
           "stamps of cameras without X-Timestamp (default 0)"},
          {"wheel-slip-sigma", "K",
           "the simulated wheels' slip: each turns (1 + N(0, K)) x the ground motion per "
           "path segment (default 0.003)"},
          {"filter-slip-variance", "V",
           "free-running timing: the wheel noise without scale states, m^2 per m per "
           "wheel (robot.yaml slip_variance_m2_per_m; default 1e-5)"},
          {"camera-poses", "cams.yaml",
           "free-running timing: the localizer's camera poses from this rig file (e.g. "
           "the demo's calibration, ~/.ros/multicam_localization_sim_extrinsics.yaml) "
           "instead of the true ones"},
          {"time-offsets", "offsets.yaml",
           "free-running timing: a warm start, the localizer's time offsets and stamp jitter "
           "from this file (its ~time_offsets_file, e.g. the demo's "
           "~/.ros/multicam_localization_sim_extrinsics_time_offsets.yaml)"},
          {"time-offset-hold-s", "S",
           "free-running timing: after a start from the cameras the time offsets are "
           "held this long (the localizer's ~time_offset_hold_s; default 5)"},
          {"trajectory", "out.csv",
           "free-running timing: write the localizer's estimate per wheel tick beside the "
           "truth and the odometry (as mcloc fuse --trajectory)"},
          {"start-from-cameras", "",
           "free-running timing: start the estimators from the first camera views "
           "(yaw from the motion), as the localizer starts in a lab, not at the true pose"},
          {"adapt-pixel-noise", "",
           "free-running timing: scale each camera's pixel covariance by a factor "
           "estimated from its innovations (the localizer's ~adapt_pixel_noise)"},
          {"no-wheel-scale", "",
           "free-running timing: the filter without wheel scale states (the whole wheel "
           "error, --filter-slip-variance, as random slip)"},
          {"filter-random-slip-variance", "V",
           "free-running timing: the slip the filter adds besides the "
           "wheel scales, m^2 per m per wheel (robot.yaml "
           "random_slip_variance_m2_per_m; default 1e-6)"},
          {"filter-scale-random-walk", "Q",
           "free-running timing: how fast the filter lets the wheel scales "
           "change, per sqrt(m) (robot.yaml wheel_scale_random_walk_per_sqrt_m; "
           "default 0.001)"},
          {"no-rolling-shutter-compensation", "",
           "free-running timing: give the localizer each observation at "
           "its frame's stamp, not at its row's exposure (the lab appearance's 30 ms rolling shutter)"},
          {"seed", "S", "simulation seed (sensor noise; default 1)"},
          {"jpeg-quality", "Q", "JPEG quality of the rendered streams (default 10, as in the lab)"},
          {"period-s", "S", "time between frames (default 0.1)"},
          {"start-s", "S", "simulated time of the first frame (default 0)"},
          {"no-sphere-correction", "", "use raw blob centroids (the sphere's ellipse centre is biased)"},
          {"write-cameras", "cams.yaml", "also write the true rig as a cams.yaml for mcloc triangulate"},
          {"fusion", "",
           "also fuse the fixes with the lab's wheel ticks (odometry + EKF): fused_rms_m, "
           "vision_rms_m, odometry_rms_m, nees_mean"},
          {"fusion-latency", "S", "with --fusion: fixes reach the filter S s after their stamp (default 0.15)"}}),
     run_evaluate});

}  // namespace
