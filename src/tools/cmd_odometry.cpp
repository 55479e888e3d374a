// mcloc odometry: wheel odometry offline from recorded raw encoder counters (CSV or JSON).
#include "command.hpp"

#include "multicam_localization/camera/atomic_file.hpp"
#include "multicam_localization/motion/diff_drive_odometry.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace {

using mcl::motion::DiffDriveOdometry;

struct TickRow {
  double t;
  long long left, right;
};

int32_t as_counter(long long v, size_t row) {
  // Counters are int32 as the hardware reports them; accept their unsigned spelling too.
  if (v < -2147483648LL || v > 4294967295LL)
    throw std::runtime_error("ticks row " + std::to_string(row) + ": counter " + std::to_string(v) + " is not a 32-bit value");
  return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(v)));
}

// CSV: a header line naming t (or stamp), left, right in any order; or JSON: [{"t", "left", "right"}]
// or {"ticks": [...]}.
std::vector<TickRow> read_ticks(const std::string& path) {
  const std::string text = mcl::tools::read_text_file(path);
  std::vector<TickRow> rows;
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && (text[first] == '[' || text[first] == '{')) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const std::exception& e) {
      throw std::runtime_error("ticks file '" + path + "' is not valid JSON: " + e.what());
    }
    const nlohmann::json& list = j.is_object() ? j.at("ticks") : j;
    for (size_t i = 0; i < list.size(); ++i) {
      const auto& r = list[i];
      if (!r.is_object() || !(r.contains("t") || r.contains("stamp")) || !r.contains("left") || !r.contains("right"))
        throw std::runtime_error("ticks entry " + std::to_string(i) + " needs t (or stamp), left and right");
      rows.push_back({r.contains("t") ? r["t"].get<double>() : r["stamp"].get<double>(), r["left"].get<long long>(),
                      r["right"].get<long long>()});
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
    const int need = std::max({it, il, ir});
    if (static_cast<int>(cells.size()) <= need)
      throw std::runtime_error("ticks CSV '" + path + "' line " + std::to_string(line_no) + ": too few columns");
    try {
      rows.push_back({std::stod(cells[it]), std::stoll(cells[il]), std::stoll(cells[ir])});
    } catch (const std::exception&) {
      throw std::runtime_error("ticks CSV '" + path + "' line " + std::to_string(line_no) + ": not numbers: " + line);
    }
  }
  return rows;
}

int run_odometry(const mcl::tools::ParsedArgs& args) {
  const auto robot = mcl::motion::read_robot_params_file(args.get("robot", "config/robot.yaml"));
  const auto rows = read_ticks(args.require("ticks"));
  if (rows.empty()) throw std::runtime_error("the ticks file holds no samples");
  DiffDriveOdometry odom(robot, static_cast<int>(args.get_int("velocity-window", 5)),
                         args.get_double("max-wheel-speed", 5.0));
  size_t backwards = 0, glitches = 0;
  std::ostringstream traj;
  traj << std::setprecision(10) << "t,x,y,yaw,v,w,var_x,var_y,var_yaw\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto st = odom.update(rows[i].t, as_counter(rows[i].left, i), as_counter(rows[i].right, i));
    if (st == DiffDriveOdometry::Status::kTimeWentBackwards) ++backwards;
    if (st == DiffDriveOdometry::Status::kImplausibleJump) ++glitches;
    const auto& p = odom.pose();
    const auto& P = odom.covariance();
    traj << rows[i].t << ',' << p.x << ',' << p.y << ',' << p.yaw << ',' << odom.linear_velocity_mps() << ','
         << odom.angular_velocity_radps() << ',' << P(0, 0) << ',' << P(1, 1) << ',' << P(2, 2) << '\n';
  }
  if (args.has("trajectory")) mcl::camera::write_file_atomically(args.get("trajectory"), traj.str());
  const auto& p = odom.pose();
  const auto& P = odom.covariance();
  mcl::tools::emit(args, {{"samples", rows.size()},
                          {"duration_s", rows.back().t - rows.front().t},
                          {"x_m", p.x},
                          {"y_m", p.y},
                          {"yaw_rad", p.yaw},
                          {"distance_m", odom.total_distance_m()},
                          {"std_x_m", std::sqrt(P(0, 0))},
                          {"std_y_m", std::sqrt(P(1, 1))},
                          {"std_yaw_rad", std::sqrt(P(2, 2))},
                          {"backwards_stamps", backwards},
                          {"glitches_dropped", glitches},
                          {"ticks_per_rev", robot.ticks_per_rev}});
  return 0;
}

MCLOC_COMMAND({"odometry",
               "wheel odometry from recorded raw encoder counters (wrap-safe, exact arcs, covariance)",
               "--ticks ticks.csv|ticks.json [--robot config/robot.yaml] [--trajectory out.csv] [--json]",
               {{"ticks", "FILE", "CSV with a header naming t, left, right, or JSON [{\"t\", \"left\", \"right\"}]"},
                {"robot", "robot.yaml", "robot parameters (default config/robot.yaml)"},
                {"trajectory", "out.csv", "write the pose, velocities and variances after every sample"},
                {"velocity-window", "N", "steps averaged for the velocities (default 5)"},
                {"max-wheel-speed", "M/S", "faster counter jumps are dropped as glitches (default 5)"}},
               run_odometry});

}  // namespace
