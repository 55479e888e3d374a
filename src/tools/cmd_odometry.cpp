// mcloc odometry: wheel odometry offline from recorded raw encoder counters (CSV or JSON).
#include "command.hpp"
#include "motion_files.hpp"

#include "multicam_localization/io/atomic_file.hpp"
#include "multicam_localization/motion/diff_drive_odometry.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace {

using mcl::motion::DiffDriveOdometry;

int run_odometry(const mcl::tools::ParsedArgs& args) {
  const auto robot = mcl::motion::read_robot_params_file(args.get("robot", "config/robot.yaml"));
  const auto rows = mcl::tools::read_ticks_file(args.require("ticks"));
  if (rows.empty()) throw std::runtime_error("the ticks file holds no samples");
  DiffDriveOdometry odom(robot, static_cast<int>(args.get_int("velocity-window", 5)),
                         args.get_double("max-wheel-speed", 5.0));
  size_t backwards = 0, glitches = 0;
  std::ostringstream traj;
  traj << std::setprecision(10) << "t,x,y,yaw,v,w,var_x,var_y,var_yaw\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto st = odom.update(rows[i].t, rows[i].left, rows[i].right);
    if (st == DiffDriveOdometry::Status::kTimeWentBackwards) ++backwards;
    if (st == DiffDriveOdometry::Status::kImplausibleJump) ++glitches;
    const auto& p = odom.pose();
    const auto& P = odom.covariance();
    traj << rows[i].t << ',' << p.x << ',' << p.y << ',' << p.yaw << ',' << odom.linear_velocity_mps() << ','
         << odom.angular_velocity_radps() << ',' << P(0, 0) << ',' << P(1, 1) << ',' << P(2, 2) << '\n';
  }
  if (args.has("trajectory")) mcl::io::write_file_atomically(args.get("trajectory"), traj.str());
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
               {{"ticks", "FILE",
                 "CSV with a header naming t, left, right; JSON [{\"t\", \"left\", \"right\"}] or sim frames"},
                {"robot", "robot.yaml", "robot parameters (default config/robot.yaml)"},
                {"trajectory", "out.csv", "write the pose, velocities and variances after every sample"},
                {"velocity-window", "N", "steps averaged for the velocities (default 5)"},
                {"max-wheel-speed", "M/S", "faster counter jumps are dropped as glitches (default 5)"}},
               run_odometry});

}  // namespace
