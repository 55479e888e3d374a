#include "motion_files.hpp"

#include "command.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace mcl::tools {

namespace {

int32_t as_counter(long long v, size_t row) {
  if (v < -2147483648LL || v > 4294967295LL)
    throw std::runtime_error("ticks row " + std::to_string(row) + ": counter " + std::to_string(v) +
                             " is not a 32-bit value");
  return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(v)));
}

double time_of(const nlohmann::json& e, const std::string& what, size_t i) {
  for (const char* key : {"t", "t_s", "stamp_s", "stamp"})
    if (e.contains(key) && e[key].is_number()) return e[key].get<double>();
  throw std::runtime_error(what + " entry " + std::to_string(i) + " has no time (t, t_s or stamp_s)");
}

bool looks_like_json(const std::string& text) {
  const size_t first = text.find_first_not_of(" \t\r\n");
  return first != std::string::npos && (text[first] == '[' || text[first] == '{');
}

nlohmann::json parse(const std::string& text, const std::string& path) {
  try {
    return nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::runtime_error("'" + path + "' is not valid JSON: " + e.what());
  }
}

}  // namespace

const nlohmann::json& json_list(const nlohmann::json& doc, const std::string& path,
                                const std::vector<std::string>& keys) {
  if (doc.is_array()) return doc;
  for (const auto& key : keys)
    if (doc.is_object() && doc.contains(key) && doc[key].is_array()) return doc[key];
  std::string names;
  for (const auto& k : keys) names += (names.empty() ? "" : " / ") + k;
  throw std::runtime_error("'" + path + "' must hold a JSON array (or an object with " + names + ")");
}

std::vector<motion::TickRecord> read_ticks_file(const std::string& path) {
  const std::string text = read_text_file(path);
  std::vector<motion::TickRecord> rows;
  if (looks_like_json(text)) {
    const nlohmann::json doc = parse(text, path);
    // mcloc sim's truth.json has 50 Hz wheel_ticks next to its 10 Hz frames: prefer them.
    const nlohmann::json& list = json_list(doc, path, {"wheel_ticks", "ticks", "frames"});
    for (size_t i = 0; i < list.size(); ++i) {
      const auto& e = list[i];
      const nlohmann::json& w = e.contains("wheel_ticks") ? e["wheel_ticks"] : e;
      if (!w.contains("left") || !w.contains("right") || !w["left"].is_number_integer() ||
          !w["right"].is_number_integer())
        throw std::runtime_error("ticks entry " + std::to_string(i) + " of '" + path +
                                 "' needs integer left and right");
      rows.push_back({time_of(e, "ticks", i), as_counter(w["left"].get<long long>(), i),
                      as_counter(w["right"].get<long long>(), i)});
    }
    return rows;
  }
  std::istringstream in(text);
  std::string line;
  int it = -1, il = -1, ir = -1;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      cell.erase(0, cell.find_first_not_of(" \t"));
      cell.erase(cell.find_last_not_of(" \t") + 1);
      cells.push_back(cell);
    }
    if (it < 0) {
      for (size_t c = 0; c < cells.size(); ++c) {
        if (cells[c] == "t" || cells[c] == "stamp" || cells[c] == "t_s") it = static_cast<int>(c);
        if (cells[c] == "left") il = static_cast<int>(c);
        if (cells[c] == "right") ir = static_cast<int>(c);
      }
      if (it < 0 || il < 0 || ir < 0)
        throw std::runtime_error("ticks CSV '" + path + "': the first line must name the columns t, left, right");
      continue;
    }
    if (static_cast<int>(cells.size()) <= std::max({it, il, ir}))
      throw std::runtime_error("ticks CSV '" + path + "' line " + std::to_string(line_no) + ": too few columns");
    try {
      rows.push_back({std::stod(cells[it]), as_counter(std::stoll(cells[il]), line_no),
                      as_counter(std::stoll(cells[ir]), line_no)});
    } catch (const std::invalid_argument&) {
      throw std::runtime_error("ticks CSV '" + path + "' line " + std::to_string(line_no) + ": not numbers: " + line);
    } catch (const std::out_of_range&) {
      throw std::runtime_error("ticks CSV '" + path + "' line " + std::to_string(line_no) +
                               ": number out of range: " + line);
    }
  }
  return rows;
}

std::vector<motion::FixRecord> read_fixes_file(const std::string& path) {
  const nlohmann::json doc = parse(read_text_file(path), path);
  const nlohmann::json& list = json_list(doc, path, {"fixes"});
  std::vector<motion::FixRecord> fixes;
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& e = list[i];
    if (e.contains("ok") && !e["ok"].get<bool>()) continue;
    if (!e.contains("position_m") || !e["position_m"].is_array() || e["position_m"].size() != 3 ||
        !e.contains("covariance_m2") || !e["covariance_m2"].is_array() || e["covariance_m2"].size() != 9)
      throw std::runtime_error("fix " + std::to_string(i) + " of '" + path +
                               "' needs position_m [x, y, z] and covariance_m2 [9, row-major]");
    motion::FixRecord f;
    f.t = time_of(e, "fix", i);
    f.arrival_t = e.contains("arrival_s") ? e["arrival_s"].get<double>() : f.t;
    for (int k = 0; k < 3; ++k) f.p_m[k] = e["position_m"][k].get<double>();
    for (int k = 0; k < 9; ++k) f.cov_m2(k / 3, k % 3) = e["covariance_m2"][k].get<double>();
    fixes.push_back(f);
  }
  return fixes;
}

std::vector<motion::TruthRecord> read_truth_file(const std::string& path) {
  const nlohmann::json doc = parse(read_text_file(path), path);
  const nlohmann::json& list = json_list(doc, path, {"frames", "truth"});
  std::vector<motion::TruthRecord> truth;
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& e = list[i];
    motion::TruthRecord r;
    r.t = time_of(e, "truth", i);
    try {
      if (e.contains("base_pose")) {
        const auto& b = e["base_pose"];
        r.map_base = {b.at("x_m").get<double>(), b.at("y_m").get<double>(), b.at("yaw_rad").get<double>()};
      } else {
        r.map_base = {e.at("x").get<double>(), e.at("y").get<double>(), e.at("yaw").get<double>()};
      }
    } catch (const nlohmann::json::exception&) {
      throw std::runtime_error("truth entry " + std::to_string(i) + " of '" + path +
                               "' needs base_pose {x_m, y_m, yaw_rad} (or x, y, yaw)");
    }
    truth.push_back(r);
  }
  std::stable_sort(truth.begin(), truth.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  return truth;
}

nlohmann::json fusion_evaluation_json(const motion::FusionEvaluation& ev) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"fused_rms_m", num(ev.fused_rms_m)},
          {"fused_max_m", num(ev.fused_max_m)},
          {"vision_rms_m", num(ev.vision_rms_m)},
          {"odometry_rms_m", num(ev.odometry_rms_m)},
          {"odometry_final_m", num(ev.odometry_final_m)},
          {"nees_mean", num(ev.nees_mean)},
          {"samples", ev.samples},
          {"fixes_received", ev.stats.fixes_received},
          {"fixes_accepted", ev.stats.fixes_accepted},
          {"fixes_rejected_outlier", ev.stats.fixes_rejected_outlier},
          {"fixes_rejected_too_old", ev.stats.fixes_rejected_too_old},
          {"fixes_rejected_invalid", ev.stats.fixes_rejected_invalid},
          {"late_measurements", ev.stats.late_measurements}};
}

void write_trajectory_csv(const std::string& path, const std::vector<motion::EvaluatedSample>& trajectory) {
  std::ostringstream out;
  out << std::setprecision(10)
      << "t,truth_x,truth_y,truth_yaw,fused_x,fused_y,fused_yaw,odom_x,odom_y,odom_yaw,var_x,var_y,var_yaw\n";
  for (const auto& s : trajectory)
    out << s.t << ',' << s.truth.x << ',' << s.truth.y << ',' << s.truth.yaw << ',' << s.fused.x << ',' << s.fused.y
        << ',' << s.fused.yaw << ',' << s.odometry.x << ',' << s.odometry.y << ',' << s.odometry.yaw << ','
        << s.fused_cov(0, 0) << ',' << s.fused_cov(1, 1) << ',' << s.fused_cov(2, 2) << '\n';
  io::write_file_atomically(path, out.str());
}

}  // namespace mcl::tools
