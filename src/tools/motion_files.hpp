// Input files of mcloc's motion commands (odometry, fuse): wheel ticks, position fixes, ground truth.
#pragma once

#include "multicam_localization/motion/fusion_evaluation.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace mcl::tools {

// Ticks: CSV with a header naming t (or stamp, t_s), left, right; or JSON [{"t", "left", "right"}],
// {"ticks": [...]}, mcloc sim's truth.json ("wheel_ticks": [{"t_s", "left", "right"}], 50 Hz) or
// sim frames ({"t_s", "wheel_ticks": {"left", "right"}}). Counters may be
// written signed (int32) or unsigned (uint32).
std::vector<motion::TickRecord> read_ticks_file(const std::string& path);
// Fixes: `mcloc triangulate --json` output ({"fixes": [{"stamp_s", "ok", "position_m", "covariance_m2"}]})
// or an array of such entries; optional "arrival_s". Entries with "ok": false are skipped.
std::vector<motion::FixRecord> read_fixes_file(const std::string& path);
// Truth: sim frames ([{"t_s", "base_pose": {"x_m", "y_m", "yaw_rad"}}] or {"frames": [...]}) or
// [{"t", "x", "y", "yaw"}]. Sorted by time on return.
std::vector<motion::TruthRecord> read_truth_file(const std::string& path);
// The metrics of an offline fusion run as mcloc prints them (fused_rms_m, vision_rms_m,
// odometry_rms_m, nees_mean, ...): the block `mcloc evaluate --fusion` adds to its JSON.
nlohmann::json fusion_evaluation_json(const motion::FusionEvaluation& ev);
// Writes an offline run's estimate per tick as CSV (atomically): t, truth, fused, odometry-only
// (x, y, yaw each) and the fused variances. `mcloc fuse --trajectory`, `mcloc evaluate --trajectory`.
void write_trajectory_csv(const std::string& path, const std::vector<motion::EvaluatedSample>& trajectory);

// The list in a JSON document: the document itself if it is an array, else its first array member
// among `keys`.
const nlohmann::json& json_list(const nlohmann::json& doc, const std::string& path,
                                const std::vector<std::string>& keys);

}  // namespace mcl::tools
