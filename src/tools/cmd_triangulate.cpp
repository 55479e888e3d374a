// mcloc triangulate: offline fixes from detector output (ObservationSet JSON) and a camera rig file.
#include "command.hpp"

#include "multicam_localization/detect/observation_fix.hpp"
#include "multicam_localization/detect/observation_synchronizer.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"

#include <algorithm>
#include <cmath>

namespace {

using namespace mcl::geometry;
using mcl::detect::find_camera;
using mcl::detect::fix_from_observation_sets;
using mcl::detect::ObservationSynchronizer;
using mcl::detect::TargetSelector;

mcl::geometry::SubsetPolicy subset_policy(const std::string& name) {
  if (name == "all") return SubsetPolicy::kAllWeighted;
  if (name == "best-pair") return SubsetPolicy::kBestPredictedPair;
  if (name == "best-subset") return SubsetPolicy::kBestPredictedSubset;
  throw mcl::tools::UsageError("--subset must be all, best-pair or best-subset, got '" + name + "'");
}

nlohmann::json names(const std::vector<RigCamera>& rig, const std::vector<int>& idx) {
  nlohmann::json out = nlohmann::json::array();
  for (int i : idx) out.push_back(rig[i].view.name);
  return out;
}

// The observations file: --observations OBS.json or positional (mcloc triangulate --json OBS.json).
std::string observations_path(const mcl::tools::ParsedArgs& args) {
  std::string obs_path = args.get("observations", "");
  if (obs_path.empty() && !args.positional().empty()) obs_path = args.positional().front();
  if (obs_path.empty())
    throw mcl::tools::UsageError("give the observations file: --observations OBS.json (or as argument)");
  return obs_path;
}

TriangulationOptions triangulation_options(const mcl::tools::ParsedArgs& args) {
  TriangulationOptions options;
  if (args.has("fixed-height")) options.fixed_height_m = args.get_double("fixed-height", 0.0);
  options.default_pixel_sigma_px = args.get_double("sigma-px", options.default_pixel_sigma_px);
  options.min_cameras = static_cast<int>(args.get_int("min-cameras", options.min_cameras));
  options.gate_chi2 = args.get_double("gate", options.gate_chi2);
  options.max_reprojection_error_px = args.get_double("max-reprojection-px", options.max_reprojection_error_px);
  options.subset = subset_policy(args.get("subset", "all"));
  options.max_cameras = static_cast<int>(args.get_int("max-cameras", 0));
  if (!(options.default_pixel_sigma_px > 0)) throw mcl::tools::UsageError("--sigma-px must be > 0");
  return options;
}

// The sets of the file (one set or an array of them), in time order.
std::vector<mcl::detect::ObservationSet> read_observation_sets(const nlohmann::json& input) {
  const nlohmann::json& list = input.is_array() ? input : nlohmann::json::array({input});
  std::vector<mcl::detect::ObservationSet> sets;
  for (size_t i = 0; i < list.size(); ++i) {
    mcl::detect::ObservationSet s;
    try {
      s = list[i].get<mcl::detect::ObservationSet>();
    } catch (const std::exception& e) {
      throw std::runtime_error("observation set " + std::to_string(i) + " is malformed: " + e.what());
    }
    sets.push_back(s);
  }
  std::stable_sort(sets.begin(), sets.end(), [](const auto& a, const auto& b) { return a.stamp_s < b.stamp_s; });
  return sets;
}

nlohmann::json fix_json(const std::vector<RigCamera>& rig, const ObservationSynchronizer::Group& group,
                        const TriangulationResult& r) {
  nlohmann::json f = {{"stamp_s", group.stamp_s},
                      {"ok", r.ok},
                      {"missing_cameras", group.missing},
                      {"rejected_cameras", names(rig, r.rejected_cameras)}};
  if (r.ok) {
    f["position_m"] = {r.position_map.x(), r.position_map.y(), r.position_map.z()};
    f["covariance_m2"] = nlohmann::json::array();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) f["covariance_m2"].push_back(r.covariance_m2(i, j));
    f["sigma_m"] = {std::sqrt(r.covariance_m2(0, 0)), std::sqrt(r.covariance_m2(1, 1)),
                    std::sqrt(r.covariance_m2(2, 2))};
    f["used_cameras"] = names(rig, r.used_cameras);
    f["residuals_px"] = r.residuals_px;
    f["chi2"] = r.chi2;
  } else {
    f["error"] = r.error;
  }
  return f;
}

int run_triangulate(const mcl::tools::ParsedArgs& args) {
  const auto rig = read_camera_rig_file(args.require("cameras"));
  const auto views = views_of(rig);
  const nlohmann::json input = mcl::tools::read_json_file(observations_path(args));
  const TriangulationOptions options = triangulation_options(args);
  TargetSelector selector;
  selector.class_name = args.get("class", "");
  if (args.has("label")) selector.label = static_cast<int>(args.get_int("label", 0));
  const double window_s = args.get_double("window-s", 0.03);

  ObservationSynchronizer sync(static_cast<int>(rig.size()), window_s, window_s);
  nlohmann::json unknown = nlohmann::json::array();
  const std::vector<mcl::detect::ObservationSet> sets = read_observation_sets(input);
  for (const auto& s : sets) {
    const int cam = find_camera(rig, s);
    if (cam < 0) {
      unknown.push_back(s.camera_name.empty() ? s.frame_id : s.camera_name);
      continue;
    }
    sync.push(cam, s);
  }

  nlohmann::json fixes = nlohmann::json::array();
  int ok = 0;
  for (const auto& group : sync.flush()) {
    const TriangulationResult r = fix_from_observation_sets(views, group.sets, selector, options);
    if (r.ok) ++ok;
    fixes.push_back(fix_json(rig, group, r));
  }
  mcl::tools::emit(args, {{"ok", true},
                          {"cameras", rig.size()},
                          {"observation_sets", sets.size()},
                          {"unknown_cameras", unknown},
                          {"fixes_ok", ok},
                          {"fixes", fixes}});
  return 0;
}

MCLOC_COMMAND({"triangulate",
               "triangulate a target from detector output of several calibrated cameras",
               "--cameras cams.yaml [--observations] OBS.json [--fixed-height Z] [--class NAME] [--label N] "
               "[--subset all|best-pair|best-subset] [--json]",
               {{"cameras", "cams.yaml",
                 "camera rig: cameras: [{name, frame_id, camera_info: file.yaml | calibration: {...}, "
                 "T_map_camera: {translation: [x,y,z], rotation: [qx,qy,qz,qw]}, pose_covariance: [36]}]"},
                {"observations", "OBS.json", "JSON array of ObservationSet (mcloc detect-* --json output)"},
                {"fixed-height", "Z", "solve x, y only with the target at height Z (m, map frame)"},
                {"class", "NAME", "only detections of this class_name"},
                {"label", "N", "only detections with this label"},
                {"sigma-px", "S", "pixel standard deviation for detections without covariance (default 0.5)"},
                {"min-cameras", "N", "minimum cameras for a fix (default 2)"},
                {"gate", "CHI2", "chi-square gate per observation, 2 dof (default 13.82 = 99.9 %)"},
                {"max-reprojection-px", "PX", "largest accepted reprojection residual (default 20)"},
                {"subset", "POLICY", "all (weighted, default), best-pair or best-subset (by predicted variance)"},
                {"max-cameras", "N", "best-subset: at most N cameras"},
                {"window-s", "S", "sets within S seconds form one fix (default 0.03)"}},
               run_triangulate});

}  // namespace
