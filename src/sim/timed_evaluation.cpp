#include "multicam_localization/sim/timed_evaluation.hpp"

#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/ingest/frame_timing.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/sim/evaluation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace mcl::sim {

namespace {

// The former pipeline: frames grouped by stamp (approximate time, one per camera), triangulated.
std::vector<motion::FixRecord> grouped_fixes(const Lab& lab, const std::vector<TimedFrame>& frames,
                                             const TimedEvaluationOptions& options, double* vision_rms_m) {
  std::vector<const TimedFrame*> detected;
  for (const auto& f : frames)
    if (f.detected) detected.push_back(&f);
  std::sort(detected.begin(), detected.end(),
            [](const TimedFrame* a, const TimedFrame* b) { return a->stamp_s < b->stamp_s; });
  std::vector<geometry::CameraView> views;
  for (int c = 0; c < lab.num_cameras(); ++c)
    views.push_back({lab.camera_name(c), lab.calibration(c).pinhole(), lab.T_map_camera(c)});
  detect::TargetSelector selector;
  selector.class_name = "marker";
  const double radius = options.sphere_correction ? lab.config().robot.marker_radius_m() : 0.0;
  std::vector<motion::FixRecord> fixes;
  double sq = 0.0;
  size_t i = 0;
  while (i < detected.size()) {
    std::vector<std::optional<detect::ObservationSet>> sets(views.size());
    const double t0 = detected[i]->stamp_s;
    double arrival = 0.0;
    int members = 0;
    for (; i < detected.size() && detected[i]->stamp_s - t0 <= options.sync_window_s; ++i) {
      const TimedFrame& f = *detected[i];
      if (sets[f.camera]) break;  // a second frame of a camera starts the next group
      detect::ObservationSet set;
      set.stamp_s = f.stamp_s;
      set.camera_name = views[f.camera].name;
      detect::Observation o;
      o.class_name = "marker";
      o.pixel = f.pixel;
      o.covariance_px2 = f.covariance_px2;
      set.observations.push_back(o);
      sets[f.camera] = set;
      arrival = std::max(arrival, f.arrival_s);
      ++members;
    }
    // A camera clock behind the sim's can stamp the first frames before t = 0, where no truth is.
    if (members < 2 || !(t0 >= 0.0)) continue;
    const auto fix = detect::fix_sphere_from_observation_sets(views, sets, selector, {}, radius);
    if (!fix.ok) continue;
    fixes.push_back({t0, arrival, fix.position_map, fix.covariance_m2});
    // Against the truth where the fix claims to be: the marker at its stamp.
    const Eigen::Vector3d at_stamp = lab.marker_position(t0);
    sq += (fix.position_map - at_stamp).head<2>().squaredNorm();
  }
  *vision_rms_m = fixes.empty() ? NAN : std::sqrt(sq / fixes.size());
  return fixes;
}

}  // namespace

std::vector<TimedFrame> observe_timed(const Lab& lab, const std::vector<CameraTiming>& timing,
                                      const TimedEvaluationOptions& options) {
  if (static_cast<int>(timing.size()) != lab.num_cameras())
    throw std::invalid_argument("observe_timed: " + std::to_string(timing.size()) + " camera timings for " +
                                std::to_string(lab.num_cameras()) + " cameras");
  if (!(options.duration_s > 0.0)) throw std::invalid_argument("observe_timed: duration_s must be > 0");
  const detect::BlobDetector detector(marker_blob_params(lab.config()));
  const double readout_s = lab.config().appearance.rolling_shutter_readout_s;
  ingest::JpegDecoder decoder;
  std::vector<TimedFrame> frames;
  for (const FrameEvent& e :
       frame_schedule(timing, options.start_s, options.start_s + options.duration_s, options.timing_seed)) {
    if (e.dropped) continue;
    TimedFrame f;
    f.camera = e.camera;
    f.index = e.index;
    f.exposure_s = e.exposure_s;
    f.arrival_s = e.arrival_s;
    const ingest::FrameStamp stamp = ingest::choose_stamp(e.camera_stamp_s, e.arrival_s, options.receipt_latency_s);
    f.stamp_s = stamp.stamp_s;
    f.camera_stamp = stamp.from_server;
    f.truth_m = lab.marker_position(e.exposure_s);
    detect::ObservationSet set = detector.detect(decoder.decode(lab.render_jpeg(e.camera, e.exposure_s)));
    // The camera's readout time is on its data sheet: the detections carry their rows' exposure.
    detect::set_rolling_shutter_offsets(set, readout_s);
    double best_area = -1.0;
    for (const auto& o : set.observations) {
      if (o.class_name != "marker") continue;
      f.candidates.push_back({o.pixel, o.covariance_px2.isZero() ? Eigen::Matrix2d::Identity() : o.covariance_px2,
                              o.area_px2, o.exposure_offset_s});
      if (o.area_px2 <= best_area) continue;
      best_area = o.area_px2;
      f.detected = true;
      f.pixel = o.pixel;
      f.covariance_px2 = o.covariance_px2.isZero() ? Eigen::Matrix2d::Identity() : o.covariance_px2;
    }
    // Truth: the marker's projection at its own row's exposure (two fixed-point steps).
    f.marker_visible = lab.marker_visible(e.camera, e.exposure_s);
    if (f.detected) {
      double t_row = e.exposure_s;
      std::optional<Eigen::Vector2d> uv;
      for (int k = 0; k < 2; ++k) {
        uv = lab.project(e.camera, lab.marker_position(t_row));
        if (!uv) break;
        t_row = row_exposure_time(lab.config().appearance, e.exposure_s, uv->y(), lab.calibration(e.camera).height);
      }
      f.false_positive = !f.marker_visible || !uv || (f.pixel - *uv).norm() > options.false_positive_px;
    }
    frames.push_back(f);
  }
  return frames;
}

namespace {

// The filter as the evaluation's options configure it, on the lab's robot.
motion::FusionParams evaluated_fusion_params(const Lab& lab, const TimedEvaluationOptions& options) {
  motion::FusionParams params;
  params.robot = robot_params_of(lab, options.slip_variance_m2_per_m);
  params.estimate_wheel_scale = options.estimate_wheel_scale;
  params.pixel_noise.adapt = options.adapt_pixel_noise;
  params.time_offset_hold_s = options.time_offset_hold_s;
  params.robot.noise.random_slip_variance_m2_per_m = options.random_slip_variance_m2_per_m;
  params.robot.noise.scale_random_walk_per_sqrt_m = options.scale_random_walk_per_sqrt_m;
  return params;
}

// Every camera (the estimator's poses and saved offsets where given) and every detected frame
// that arrived within the run, as the localizer receives them.
motion::FusionInputs per_camera_inputs(const Lab& lab, const motion::FusionInputs& run,
                                       const std::vector<TimedFrame>& frames, const TimedEvaluationOptions& options) {
  motion::FusionInputs inputs;
  inputs.ticks = run.ticks;
  inputs.truth = run.truth;
  for (int c = 0; c < lab.num_cameras(); ++c) {
    motion::CameraSetup setup;
    setup.model.name = lab.camera_name(c);
    setup.model.camera = lab.calibration(c).pinhole();
    const auto pose = options.estimator_camera_poses.find(lab.camera_name(c));
    setup.model.T_map_camera = pose != options.estimator_camera_poses.end() ? pose->second : lab.T_map_camera(c);
    setup.model.marker_radius_m = options.sphere_correction ? lab.config().robot.marker_radius_m() : 0.0;
    const auto saved = options.estimator_time_offsets.find(lab.camera_name(c));
    // As the localizer starts from its ~time_offsets_file (a file written just now: no drift since).
    if (saved != options.estimator_time_offsets.end())
      setup.timing = motion::warm_started(setup.timing, saved->second, 0.0);
    inputs.cameras.push_back(setup);
  }
  const double t1 = options.start_s + options.duration_s;
  for (const auto& f : frames) {
    if (!f.detected || f.arrival_s > t1) continue;
    motion::CameraObservationRecord record{f.camera, f.stamp_s, f.arrival_s, f.pixel, f.covariance_px2, f.candidates};
    if (!options.rolling_shutter_compensation)
      for (auto& c : record.candidates) c.exposure_offset_s = 0.0;
    inputs.observations.push_back(record);
  }
  return inputs;
}

// The run's figures and the options behind them.
nlohmann::json run_json(const Lab& lab, const TimedEvaluationOptions& options, const motion::FusionParams& params,
                        const motion::FusionEvaluation& ev, double vision_rms, size_t former_fixes,
                        const motion::FusionEvaluation& ev_former) {
  nlohmann::json j;
  j["duration_s"] = options.duration_s;
  j["appearance"] = name_of(lab.config().appearance.preset);
  j["rolling_shutter_readout_s"] = lab.config().appearance.rolling_shutter_readout_s;
  j["rolling_shutter_compensation"] = options.rolling_shutter_compensation;
  j["filter_slip_variance_m2_per_m"] = options.slip_variance_m2_per_m;
  j["filter_estimates_wheel_scale"] = options.estimate_wheel_scale;
  j["filter_adapts_pixel_noise"] = options.adapt_pixel_noise;
  j["filter_time_offset_hold_s"] = options.time_offset_hold_s;
  j["tick_stall_probability"] = options.tick_stall_probability;
  if (options.estimate_wheel_scale) {
    j["filter_random_slip_variance_m2_per_m"] = params.robot.noise.random_slip_variance();
    j["filter_scale_random_walk_per_sqrt_m"] = params.robot.noise.scale_random_walk_per_sqrt_m;
    j["wheel_scale_errors"] = {{"left", ev.wheel_scale_errors.x()},
                               {"right", ev.wheel_scale_errors.y()},
                               {"left_std", ev.wheel_scale_std.x()},
                               {"right_std", ev.wheel_scale_std.y()}};
  }
  j["fused_rms_m"] = number_or_null(ev.fused_rms_m);
  j["fused_max_m"] = number_or_null(ev.fused_max_m);
  j["nees_per_dof"] = number_or_null(ev.nees_mean / 3.0);
  j["nees_position_per_dof"] = number_or_null(ev.nees_position_mean / 2.0);
  j["nees_yaw"] = number_or_null(ev.nees_yaw_mean);
  j["odometry_rms_m"] = number_or_null(ev.odometry_rms_m);
  j["vision_rms_m"] = number_or_null(vision_rms);
  j["fused_to_vision"] = number_or_null(ev.fused_rms_m / vision_rms);
  j["former_pipeline"] = {{"what", "approximate-time triangulation (window " + std::to_string(options.sync_window_s) +
                                       " s) then fusion of the fixes"},
                          {"fixes", former_fixes},
                          {"vision_rms_m", number_or_null(vision_rms)},
                          {"fused_rms_m", number_or_null(ev_former.fused_rms_m)},
                          {"fused_max_m", number_or_null(ev_former.fused_max_m)},
                          {"nees_per_dof", number_or_null(ev_former.nees_mean / 3.0)}};
  return j;
}

// Camera c's frames, detections and time offset (estimate against the truth: the mean of its
// frames' stamp - exposure once the offset has settled).
nlohmann::json camera_json(int c, const std::vector<TimedFrame>& frames, const motion::CameraEvaluation& est,
                           const CameraTiming& timing, const TimedEvaluationOptions& options) {
  int received = 0, detected = 0, settled = 0, camera_stamped = 0, false_positives = 0, visible = 0;
  double offset_sum = 0.0;
  for (const auto& f : frames) {
    if (f.camera != c) continue;
    ++received;
    detected += f.detected ? 1 : 0;
    false_positives += f.false_positive ? 1 : 0;
    visible += f.marker_visible ? 1 : 0;
    camera_stamped += f.camera_stamp ? 1 : 0;
    if (f.exposure_s >= options.start_s + options.offset_settle_s) {
      offset_sum += f.stamp_s - f.exposure_s;
      ++settled;
    }
  }
  const double truth_s = settled ? offset_sum / settled : NAN;
  nlohmann::json cj;
  cj["name"] = est.name;
  cj["frames_received"] = received;
  cj["frames_detected"] = detected;
  cj["observation_rate_hz"] = detected / options.duration_s;
  // Detections that are not the marker (distractors, occluders): the gating layer must reject them.
  cj["frames_marker_visible"] = visible;
  cj["false_positives"] = false_positives;
  cj["false_positive_rate"] = number_or_null(detected ? static_cast<double>(false_positives) / detected : NAN);
  cj["stamps"] = camera_stamped * 2 > received ? "camera clock (X-Timestamp)" : "receipt time";
  cj["time_offset_ms"] = est.time_offset_s * 1e3;
  cj["time_offset_std_ms"] = est.time_offset_std_s * 1e3;
  cj["stamp_jitter_ms"] = est.jitter_s * 1e3;
  cj["pixel_noise_scale"] = est.pixel_noise_scale;
  cj["time_offset_truth_ms"] = number_or_null(truth_s * 1e3);
  cj["time_offset_error_ms"] = number_or_null((est.time_offset_s - truth_s) * 1e3);
  cj["accepted"] = est.stats.accepted;
  cj["rejected_outlier"] = est.stats.rejected_outlier;
  cj["timing"] = {{"phase_s", timing.phase_s},
                  {"latency_mean_s", timing.latency_mean_s},
                  {"latency_jitter_s", timing.latency_jitter_s},
                  {"sends_timestamp", timing.sends_timestamp},
                  {"stamp_offset_s", timing.stamp_offset_s},
                  {"drop_probability", timing.drop_probability}};
  return cj;
}

// Around the room's light step (the lab appearance's switched light), per camera: of its frames that
// show the marker (truth), how many gave a detection of it in the second before the step, the second
// after it and the second after that; then the fused error over the second after the step. Null
// when the run does not span the second before the step and the two after it.
bool run_spans_light_step(const Lab& lab, const TimedEvaluationOptions& options) {
  const double step_s = lab.config().appearance.light_step_s;
  return step_s - 1.0 >= options.start_s && step_s + 2.0 <= options.start_s + options.duration_s;
}

nlohmann::json light_step_json(const Lab& lab, const std::vector<TimedFrame>& frames,
                               const motion::FusionEvaluation& ev, const TimedEvaluationOptions& options) {
  if (!run_spans_light_step(lab, options)) return nullptr;
  const AppearanceParams& a = lab.config().appearance;
  const double step_s = a.light_step_s;
  nlohmann::json cameras = nlohmann::json::object();
  for (int c = 0; c < lab.num_cameras(); ++c) {
    std::array<int, 3> visible{}, found{};  // [-1, 0), [0, 1), [1, 2) s from the step
    for (const TimedFrame& f : frames) {
      const double since_s = f.exposure_s - step_s;
      if (f.camera != c || !f.marker_visible || since_s < -1.0 || since_s >= 2.0) continue;
      const size_t bin = since_s < 0.0 ? 0 : since_s < 1.0 ? 1 : 2;
      ++visible[bin];
      found[bin] += f.detected && !f.false_positive ? 1 : 0;
    }
    nlohmann::json cj;
    const char* names[] = {"before", "first_second_after", "second_second_after"};
    for (size_t bin = 0; bin < 3; ++bin)
      cj[names[bin]] = {{"frames_showing_marker", visible[bin]}, {"detected", found[bin]}};
    cameras[ev.cameras.at(static_cast<size_t>(c)).name] = cj;
  }
  double sq_m2 = 0.0, max_m = 0.0;
  int n = 0;
  for (const motion::EvaluatedSample& e : ev.trajectory) {
    if (e.t < step_s || e.t >= step_s + 1.0) continue;
    const double err_m = std::hypot(e.fused.x - e.truth.x, e.fused.y - e.truth.y);
    sq_m2 += err_m * err_m;
    max_m = std::max(max_m, err_m);
    ++n;
  }
  return {{"at_s", step_s},
          {"factor", a.light_step_factor},
          {"cameras", cameras},
          {"fused_rms_m_in_1s_after", number_or_null(n ? std::sqrt(sq_m2 / n) : NAN)},
          {"fused_max_m_in_1s_after", number_or_null(n ? max_m : NAN)}};
}

}  // namespace

nlohmann::json evaluate_timed(const Lab& lab, const std::vector<CameraTiming>& timing,
                              const std::vector<TimedFrame>& frames, const TimedEvaluationOptions& options,
                              std::vector<motion::EvaluatedSample>* track) {
  const double t0 = options.start_s, t1 = options.start_s + options.duration_s;
  WheelTickTiming tick_timing;
  tick_timing.rate_hz = options.tick_rate_hz;
  tick_timing.stall_probability = options.tick_stall_probability;
  const motion::FusionInputs run = lab_ticks_and_truth(lab, wheel_tick_times(tick_timing, t0, t1, options.timing_seed));
  const motion::FusionParams params = evaluated_fusion_params(lab, options);

  motion::EvaluationOptions eval;
  eval.initialize_from_truth = options.initialize_from_truth;
  eval.keep_trajectory = track != nullptr || run_spans_light_step(lab, options);  // the step's fused error
  const motion::FusionEvaluation ev =
      motion::evaluate_fusion(params, per_camera_inputs(lab, run, frames, options), eval);
  if (track) *track = ev.trajectory;
  eval.keep_trajectory = false;

  // The former path on the same frames: approximate-time triangulation, then fusion of the fixes.
  double vision_rms = NAN;
  motion::FusionInputs former;
  former.ticks = run.ticks;
  former.truth = run.truth;
  former.fixes = grouped_fixes(lab, frames, options, &vision_rms);
  const motion::FusionEvaluation ev_former = motion::evaluate_fusion(params, former, eval);

  nlohmann::json j = run_json(lab, options, params, ev, vision_rms, former.fixes.size(), ev_former);
  nlohmann::json cams = nlohmann::json::array();
  nlohmann::json offsets_ms = nlohmann::json::object(), offset_errors_ms = nlohmann::json::object();
  for (int c = 0; c < lab.num_cameras(); ++c) {
    const auto& est = ev.cameras.at(static_cast<size_t>(c));
    nlohmann::json cj = camera_json(c, frames, est, timing[c], options);
    offsets_ms[est.name] = cj["time_offset_ms"];
    offset_errors_ms[est.name] = cj["time_offset_error_ms"];
    cams.push_back(std::move(cj));
  }
  j["cameras"] = cams;
  j["camera_time_offsets_ms"] = offsets_ms;
  j["camera_time_offset_errors_ms"] = offset_errors_ms;
  j["light_step"] = light_step_json(lab, frames, ev, options);
  return j;
}

}  // namespace mcl::sim
