// mcloc odometry as a user runs it: the real executable on a ticks file with wrapping counters.
#include "../motion/synthetic_run.hpp"

#include "../common/run_mcloc.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

namespace {

McLocRun run(const std::string& args) { return run_mcloc(args); }

std::string temp_path(const std::string& name) { return testing::TempDir() + "mcl_motion_" + name; }

}  // namespace

TEST(McLocOdometry, ArcFromCsvMatchesTheClosedForm) {
  const mcl::motion::RobotParams robot;  // = config/robot.yaml
  // A circle of constant curvature, left 300 and right 500 ticks per step, counters wrapping.
  const std::string csv = temp_path("ticks.csv");
  {
    std::ofstream f(csv);
    f << "t,left,right\n";
    int32_t l = 2147483647 - 5000, r = -2147483647 + 5000;
    for (int i = 0; i <= 200; ++i) {
      f << 0.02 * i << ',' << l << ',' << r << '\n';
      l = static_cast<int32_t>(static_cast<uint32_t>(l) + 300u);
      r = static_cast<int32_t>(static_cast<uint32_t>(r) - 500u);  // right encoder inverted
    }
  }
  const std::string robot_yaml = std::string(MCL_SOURCE_DIR) + "/config/robot.yaml";
  const auto res =
      run("odometry --json --ticks " + csv + " --robot " + robot_yaml + " --trajectory " + temp_path("traj.csv"));
  ASSERT_EQ(res.exit_code, 0) << res.out;
  const auto j = nlohmann::json::parse(res.out);
  const double m = robot.metres_per_tick(), L = robot.axle_length_m;
  const double R = 0.5 * L * 800.0 / 200.0, th = 200 * 200 * m / L;
  EXPECT_NEAR(j.at("x_m").get<double>(), R * std::sin(th), 1e-9);
  EXPECT_NEAR(j.at("y_m").get<double>(), R * (1 - std::cos(th)), 1e-9);
  EXPECT_EQ(j.at("samples").get<int>(), 201);
  EXPECT_EQ(j.at("glitches_dropped").get<int>(), 0);
  EXPECT_GT(j.at("std_y_m").get<double>(), 0.0);
  std::ifstream traj(temp_path("traj.csv"));
  std::string header;
  std::getline(traj, header);
  EXPECT_EQ(header.rfind("t,x,y,yaw", 0), 0u);

  // JSON input gives the same answer; a malformed file is a clear error, exit 1.
  const std::string json_path = temp_path("ticks.json");
  {
    std::ofstream f(json_path);
    f << R"({"ticks": [{"t": 0, "left": 0, "right": 0}, {"t": 0.1, "left": 22016, "right": -22016}]})";
  }
  const auto r2 = run("odometry --json --ticks " + json_path + " --robot " + robot_yaml);
  ASSERT_EQ(r2.exit_code, 0) << r2.out;
  EXPECT_NEAR(nlohmann::json::parse(r2.out).at("x_m").get<double>(), 2 * M_PI * robot.wheel_radius_m, 1e-12);
  {
    std::ofstream f(csv);
    f << "time,a,b\n0,1,2\n";
  }
  const auto r3 = run("odometry --json --ticks " + csv + " --robot " + robot_yaml);
  EXPECT_EQ(r3.exit_code, 1);
  EXPECT_NE(r3.out.find("t, left, right"), std::string::npos) << r3.out;
}

// mcloc fuse on files in the formats of the sim (frames with base_pose and wheel_ticks) and of
// mcloc triangulate (fixes): the same figures as the core evaluation, fused well below vision-only.
TEST(McLocFuse, SimFramesAndTriangulatorFixes) {
  mcl::motion::RobotParams robot;
  mcl::motion::synthetic::RunParams rc;
  rc.duration_s = 30.0;
  rc.latency_s = 0.0;  // stamped arrival is given on the command line
  const auto drive = mcl::motion::synthetic::simulate(robot, rc);
  nlohmann::json frames = nlohmann::json::array(), fixes = nlohmann::json::array();
  for (size_t i = 0; i < drive.t.size(); ++i)
    frames.push_back(
        {{"t_s", drive.t[i]},
         {"base_pose", {{"x_m", drive.truth[i].x}, {"y_m", drive.truth[i].y}, {"yaw_rad", drive.truth[i].yaw}}},
         {"wheel_ticks", {{"left", drive.ticks[i].left}, {"right", drive.ticks[i].right}}}});
  for (const auto& f : drive.fixes) {
    nlohmann::json cov = nlohmann::json::array();
    for (int k = 0; k < 9; ++k) cov.push_back(f.cov(k / 3, k % 3));
    fixes.push_back(
        {{"stamp_s", f.t}, {"ok", true}, {"position_m", {f.p.x(), f.p.y(), f.p.z()}}, {"covariance_m2", cov}});
  }
  fixes.push_back({{"stamp_s", 3.0}, {"ok", false}, {"error", "too few cameras"}});  // skipped
  std::ofstream(temp_path("frames.json")) << nlohmann::json{{"frames", frames}}.dump();
  std::ofstream(temp_path("fixes.json")) << nlohmann::json{{"fixes", fixes}}.dump();
  // The lab's robot.yaml, less its random_slip_variance_m2_per_m: the synthetic robot's wheel error
  // is all random slip (slip_variance_m2_per_m), with no scale error beside it.
  const std::string robot_yaml = temp_path("robot_random_slip.yaml");
  {
    std::ifstream in(std::string(MCL_SOURCE_DIR) + "/config/robot.yaml");
    std::ofstream out(robot_yaml);
    for (std::string line; std::getline(in, line);)
      if (line.rfind("random_slip_variance_m2_per_m", 0) != 0) out << line << "\n";
  }
  const auto res = run("fuse --json --latency 0.15 --fixes " + temp_path("fixes.json") + " --truth " +
                       temp_path("frames.json") + " --robot " + robot_yaml);
  ASSERT_EQ(res.exit_code, 0) << res.out;
  const auto j = nlohmann::json::parse(res.out);
  EXPECT_EQ(j.at("fixes").get<int>(), static_cast<int>(drive.fixes.size()));
  EXPECT_LT(j.at("fused_rms_m").get<double>(), 0.7 * j.at("vision_rms_m").get<double>());
  EXPECT_GT(j.at("odometry_rms_m").get<double>(), j.at("fused_rms_m").get<double>());
  EXPECT_GT(j.at("nees_mean").get<double>(), 1.5);
  EXPECT_LT(j.at("nees_mean").get<double>(), 4.5);
  EXPECT_GT(j.at("late_measurements").get<int>(), 200);  // every fix arrived after newer odometry

  // The same run through the core directly gives the same figures.
  auto rec = mcl::motion::synthetic::to_records(drive);
  for (auto& f : rec.fixes) f.arrival_t = f.t + 0.15;
  mcl::motion::FusionParams cfg;
  cfg.robot = robot;
  const auto ev = mcl::motion::evaluate_fusion(cfg, rec.ticks, rec.fixes, rec.truth);
  EXPECT_NEAR(j.at("fused_rms_m").get<double>(), ev.fused_rms_m, 1e-9);
  EXPECT_NEAR(j.at("nees_mean").get<double>(), ev.nees_mean, 1e-6);

  // A fixes file without positions is a clear error.
  std::ofstream(temp_path("bad.json")) << R"([{"stamp_s": 1.0}])";
  const auto bad = run("fuse --json --fixes " + temp_path("bad.json") + " --truth " + temp_path("frames.json") +
                       " --robot " + robot_yaml);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.out.find("position_m"), std::string::npos) << bad.out;
}
