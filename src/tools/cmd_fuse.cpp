// mcloc fuse: the localizer offline. Wheel ticks + position fixes -> odometry + EKF, scored against
// a ground truth (sim frames): fused / vision-only / odometry-only RMS and NEES.
#include "command.hpp"
#include "motion_files.hpp"

#include "multicam_localization/motion/fusion_evaluation.hpp"

#include <cmath>

namespace {

int run_fuse(const mcl::tools::ParsedArgs& args) {
  mcl::motion::FusionParams config;
  config.robot = mcl::motion::read_robot_params_file(args.get("robot", "config/robot.yaml"));
  config.history_length_s = args.get_double("history", config.history_length_s);
  config.mahalanobis_threshold = args.get_double("gate", config.mahalanobis_threshold);
  const std::string truth_path = args.require("truth");
  const auto truth = mcl::tools::read_truth_file(truth_path);
  const auto ticks = mcl::tools::read_ticks_file(args.get("ticks", truth_path));
  auto fixes = mcl::tools::read_fixes_file(args.require("fixes"));
  const double latency = args.get_double("latency", 0.0);
  if (!(latency >= 0.0)) throw mcl::tools::UsageError("--latency must be >= 0 seconds");
  for (auto& f : fixes) f.arrival_t = std::max(f.arrival_t, f.t + latency);
  mcl::motion::EvaluationOptions options;
  options.initialize_from_truth = !args.flag("init-from-fix");
  options.keep_trajectory = args.has("trajectory");
  const auto ev = mcl::motion::evaluate_fusion(config, ticks, fixes, truth, options);
  if (args.has("trajectory")) mcl::tools::write_trajectory_csv(args.get("trajectory"), ev.trajectory);
  nlohmann::json result = mcl::tools::fusion_evaluation_json(ev);
  result["ok"] = true;
  result["ticks"] = ticks.size();
  result["fixes"] = fixes.size();
  mcl::tools::emit(args, result);
  return 0;
}

MCLOC_COMMAND({"fuse",
               "fuse wheel ticks and position fixes offline (odometry + EKF) and score them against ground truth",
               "--fixes fixes.json --truth frames.json [--ticks ticks.csv] [--robot config/robot.yaml] "
               "[--latency S] [--trajectory out.csv] [--json]",
               {{"fixes", "fixes.json",
                 "position fixes: mcloc triangulate --json output (stamp_s, position_m, covariance_m2)"},
                {"truth", "frames.json", "ground truth: sim frames (t_s, base_pose, wheel_ticks) or [{t, x, y, yaw}]"},
                {"ticks", "FILE", "wheel ticks (CSV t,left,right or JSON); default: the truth file's wheel_ticks"},
                {"robot", "robot.yaml", "robot parameters (default config/robot.yaml)"},
                {"latency", "S", "deliver each fix S seconds after its stamp (exercises the late-fix path)"},
                {"history", "S", "how late a fix may be (default 2 s)"},
                {"gate", "D", "Mahalanobis gate (default 4; <= 0 disables)"},
                {"init-from-fix", "", "initialize from the first fix (yaw 0) instead of the true start pose"},
                {"trajectory", "out.csv", "write truth, fused and odometry-only poses per tick"}},
               run_fuse});

}  // namespace
