// End-to-end rostest on the simulated lab (sim_pipeline.test runs launch/sim_lab.launch; replay.test
// runs launch/replay.launch on test/data/sim_replay_free_running.bag, recorded by `make record-demo`): the fused
// base_link track against the sim's ground truth, the tf tree REP-105 asks for, the rates of every
// stage, and a camera going offline mid-run (localization goes on, diagnostics name the camera).
#include "multicam_localization/Avoidance.h"
#include "multicam_localization/Observations.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>

namespace {

const std::vector<std::string> kCameras{"cam1", "cam2", "cam3", "cam4"};

// Counts messages per topic inside a time window and scores the fused track against the truth.
class Recorder {
 public:
  explicit Recorder(ros::NodeHandle& nh) {
    subs_.push_back(nh.subscribe("/ground_truth/pose", 200, &Recorder::on_truth, this));
    subs_.push_back(nh.subscribe("/localizer/pose", 200, &Recorder::on_fused, this));
    subs_.push_back(nh.subscribe("/diagnostics", 50, &Recorder::on_diagnostics, this));
    count<geometry_msgs::PoseWithCovarianceStamped>(nh, "/pose");
    count<nav_msgs::Odometry>(nh, "/odom");
    count<multicam_localization::Avoidance>(nh, "/stereo/avoidance");
    for (const auto& c : kCameras) {
      count<sensor_msgs::CompressedImage>(nh, "/" + c + "/image_raw/compressed");
      count<multicam_localization::Observations>(nh, "/" + c + "/blobs");
    }
  }

  // Starts a measuring window: counts, errors and diagnostics from now on.
  void start_window() {
    std::lock_guard<std::mutex> lock(mutex_);
    counts_.clear();
    errors_m_.clear();
    diagnostics_.clear();
    window_start_ = ros::Time::now();
  }
  double window_s() const { return (ros::Time::now() - window_start_).toSec(); }
  double rate_hz(const std::string& topic) {
    std::lock_guard<std::mutex> lock(mutex_);
    return counts_[topic] / window_s();
  }
  size_t fused_count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return total_fused_;
  }
  // Stamp of the first ground-truth pose (the sim's start), or NaN before one arrived.
  double first_truth_s() {
    std::lock_guard<std::mutex> lock(mutex_);
    return first_truth_s_;
  }
  // RMS and max horizontal error of the fused base_link in the window.
  std::pair<double, double> fused_error_m() {
    std::lock_guard<std::mutex> lock(mutex_);
    double sum2 = 0, max = 0;
    for (double e : errors_m_) {
      sum2 += e * e;
      max = std::max(max, e);
    }
    return {errors_m_.empty() ? NAN : std::sqrt(sum2 / errors_m_.size()), max};
  }
  size_t scored() {
    std::lock_guard<std::mutex> lock(mutex_);
    return errors_m_.size();
  }
  // Newest status per diagnostic name seen in the window.
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics() {
    std::lock_guard<std::mutex> lock(mutex_);
    return diagnostics_;
  }

 private:
  template <class M>
  void count(ros::NodeHandle& nh, const std::string& topic) {
    subs_.push_back(nh.subscribe<M>(topic, 100, [this, topic](const typename M::ConstPtr&) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_[topic];
    }));
  }
  void on_truth(const geometry_msgs::PoseStamped& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (std::isnan(first_truth_s_)) first_truth_s_ = msg.header.stamp.toSec();
    truth_.push_back({msg.header.stamp.toSec(), msg.pose.position.x, msg.pose.position.y});
    while (truth_.size() > 2000) truth_.pop_front();
    try_score();
  }
  void on_fused(const geometry_msgs::PoseWithCovarianceStamped& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++total_fused_;
    ++counts_["/localizer/pose"];
    pending_.push_back({msg.header.stamp.toSec(), msg.pose.pose.position.x, msg.pose.pose.position.y});
    try_score();
  }
  // Fused poses are scored once the truth brackets their stamp (linear interpolation at 50 Hz).
  void try_score() {
    while (!pending_.empty() && truth_.size() >= 2 && truth_.back().t >= pending_.front().t) {
      const Sample f = pending_.front();
      pending_.pop_front();
      if (f.t < truth_.front().t) continue;
      for (size_t i = 1; i < truth_.size(); ++i) {
        if (truth_[i].t < f.t) continue;
        const Sample& a = truth_[i - 1];
        const Sample& b = truth_[i];
        const double u = b.t > a.t ? (f.t - a.t) / (b.t - a.t) : 0.0;
        if (ros::Time(f.t) >= window_start_)
          errors_m_.push_back(std::hypot(f.x - (a.x + u * (b.x - a.x)), f.y - (a.y + u * (b.y - a.y))));
        break;
      }
    }
  }
  void on_diagnostics(const diagnostic_msgs::DiagnosticArray& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : msg.status) diagnostics_[s.name] = s;
  }

  struct Sample {
    double t, x, y;
  };
  std::mutex mutex_;
  std::vector<ros::Subscriber> subs_;
  std::map<std::string, int> counts_;
  std::deque<Sample> truth_, pending_;
  std::vector<double> errors_m_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics_;
  ros::Time window_start_;
  size_t total_fused_ = 0;
  double first_truth_s_ = NAN;
};

bool wait_for(const std::function<bool()>& cond, double wall_s) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(wall_s);
  while (ros::ok() && ros::WallTime::now() < end) {
    if (cond()) return true;
    ros::WallDuration(0.1).sleep();
  }
  return cond();
}

std::string value_of(const diagnostic_msgs::DiagnosticStatus& s, const std::string& key) {
  for (const auto& kv : s.values)
    if (kv.key == key) return kv.value;
  return "";
}

struct Fixture {
  ros::NodeHandle nh;
  tf2_ros::Buffer tf{ros::Duration(30.0)};
  tf2_ros::TransformListener listener{tf};
  Recorder rec{nh};
  ros::AsyncSpinner spinner{2};
  Fixture() { spinner.start(); }
};
Fixture* fx = nullptr;

// Each test waits for the pipeline itself, so it passes or fails alone (--gtest_filter) as in the
// suite: calibration at start-up and the first fused pose take up to a minute or two.
void wait_for_pipeline() {
  ASSERT_TRUE(wait_for([] { return fx->rec.fused_count() > 0; }, 150.0))
      << "no fused pose on /localizer/pose: calibration at start-up or the triangulator failed";
}

// Bounds. Fused: the 10 mm target at default settings (free-running cameras, a cold start); five
// sim_pipeline.test runs at 5-25 s measured 1.6-7.2 mm (docs/replay-and-tests.md). Rates: the cameras stream 10 fps and
// the odometry runs at 50 Hz; the lower bounds leave room for a loaded CI machine, not for a stage that stalls.
constexpr double kFusedRmsBoundM = 0.010;
constexpr double kMinFrameRateHz = 7.0;
constexpr double kMinOdomRateHz = 40.0;

// Also run by replay.test on the recorded bag (shorter windows: ~warmup_s + window_s of the bag).
TEST(SimPipeline, FusedTrackTfTreeAndRates) {
  ros::NodeHandle pnh("~");
  const double warmup_s = pnh.param("warmup_s", 5.0);  // the start-up transient: yaw from the first 0.1 m
  const double window_s = pnh.param("window_s", 20.0);
  ASSERT_NO_FATAL_FAILURE(wait_for_pipeline());
  // With a camera dropped mid-run (sim_pipeline.test), this window must end before the drop: every
  // camera is expected to stream through it.
  if (const double drop_after_s = pnh.param("drop_after_s", -1.0); drop_after_s > 0) {
    const double ends_s = ros::Time::now().toSec() + warmup_s + window_s - fx->rec.first_truth_s();
    ASSERT_LT(ends_s, drop_after_s) << "the window would end " << ends_s
                                    << " s after the sim's start, after the camera "
                                    << "drop at " << drop_after_s << " s: raise drop_after_s in sim_pipeline.test";
  }
  ros::WallDuration(warmup_s).sleep();
  fx->rec.start_window();
  ros::WallDuration(window_s).sleep();
  const auto [rms, max] = fx->rec.fused_error_m();
  std::cout << "fused base_link vs truth over " << fx->rec.window_s() << " s: RMS " << rms * 1000 << " mm, max "
            << max * 1000 << " mm (" << fx->rec.scored() << " poses)" << std::endl;
  EXPECT_GT(fx->rec.scored(), static_cast<size_t>(kMinOdomRateHz * window_s));
  EXPECT_LT(rms, kFusedRmsBoundM);
  EXPECT_LT(max, 4 * kFusedRmsBoundM);

  // Every frame is detected and (nearly) every synchronized set of frames gives a fix.
  const double min_frame_rate_hz = pnh.param("min_frame_rate_hz", kMinFrameRateHz);
  double slowest_camera_hz = 1e9;
  for (const auto& c : kCameras) {
    const double frames = fx->rec.rate_hz("/" + c + "/image_raw/compressed");
    slowest_camera_hz = std::min(slowest_camera_hz, frames);
    EXPECT_GT(frames, min_frame_rate_hz) << c;
    EXPECT_GT(fx->rec.rate_hz("/" + c + "/blobs"), 0.9 * frames) << c;
  }
  std::cout << "rates (Hz): slowest camera " << slowest_camera_hz << ", fixes " << fx->rec.rate_hz("/pose") << ", odom "
            << fx->rec.rate_hz("/odom") << ", fused " << fx->rec.rate_hz("/localizer/pose") << std::endl;
  EXPECT_GT(fx->rec.rate_hz("/pose"), 0.85 * slowest_camera_hz);
  EXPECT_GT(fx->rec.rate_hz("/odom"), kMinOdomRateHz);
  EXPECT_GT(fx->rec.rate_hz("/localizer/pose"), kMinOdomRateHz);
  // The robot's stereo pair (sim_lab ~stereo_rate_hz 5) feeds stereo_avoidance (not in a replay).
  if (pnh.param("expect_stereo", true)) {
    std::cout << "stereo avoidance " << fx->rec.rate_hz("/stereo/avoidance") << " Hz" << std::endl;
    EXPECT_GT(fx->rec.rate_hz("/stereo/avoidance"), 3.0);
    EXPECT_TRUE(fx->tf.canTransform("base_link", "stereo_left_optical", ros::Time(0)));
  }

  // tf: map -> <cam>_optical (calibrated at start-up, close to the sim's true poses),
  // map -> odom -> base_link -> marker.
  for (const auto& c : kCameras) {
    geometry_msgs::TransformStamped est, truth;
    ASSERT_NO_THROW(est = fx->tf.lookupTransform("map", c + "_optical", ros::Time(0))) << c;
    ASSERT_NO_THROW(truth = fx->tf.lookupTransform("map", "truth/" + c + "_optical", ros::Time(0))) << c;
    const auto& a = est.transform.translation;
    const auto& b = truth.transform.translation;
    EXPECT_LT(std::sqrt(std::pow(a.x - b.x, 2) + std::pow(a.y - b.y, 2) + std::pow(a.z - b.z, 2)), 0.05) << c;
  }
  for (const auto& [parent, child] : std::vector<std::pair<std::string, std::string>>{
           {"map", "odom"}, {"odom", "base_link"}, {"base_link", "marker"}, {"map", "marker"}}) {
    EXPECT_TRUE(fx->tf.canTransform(parent, child, ros::Time(0))) << parent << " -> " << child;
  }
  const auto diags = fx->rec.diagnostics();
  size_t localizer_statuses = 0;
  for (const auto& [name, s] : diags) {
    if (name.find("localizer") == std::string::npos) continue;
    ++localizer_statuses;
    EXPECT_EQ(s.level, diagnostic_msgs::DiagnosticStatus::OK) << name << ": " << s.message;
  }
  EXPECT_GT(localizer_statuses, 0u) << "no localizer status on /diagnostics in the " << window_s << " s window";
}

// After drop_after_s the sim closes cam3's server (an unplugged IP camera): fixes go on from the
// other three cameras, the fused error stays bounded, and the diagnostics say which camera is gone.
TEST(SimPipeline, CameraDroppedMidRun) {
  ros::NodeHandle pnh("~");
  const std::string dropped = pnh.param<std::string>("drop_camera", "cam3");
  const double drop_after_s = pnh.param("drop_after_s", 45.0);
  ASSERT_NO_FATAL_FAILURE(wait_for_pipeline());
  // Wait for the triangulator to notice (it names cameras silent for 2 s).
  std::string triangulator_message;
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& [name, s] : fx->rec.diagnostics())
          if (name.find("triangulator") != std::string::npos && s.message.find(dropped) != std::string::npos) {
            triangulator_message = s.message;
            return true;
          }
        return false;
      },
      drop_after_s + 60.0))
      << "the triangulator's diagnostics never named " << dropped;
  std::cout << "triangulator: " << triangulator_message << std::endl;
  fx->rec.start_window();
  ros::WallDuration(10.0).sleep();
  const auto [rms, max] = fx->rec.fused_error_m();
  std::cout << "without " << dropped << ": fused RMS " << rms * 1000 << " mm, max " << max * 1000 << " mm, fixes "
            << fx->rec.rate_hz("/pose") << " Hz" << std::endl;
  EXPECT_EQ(fx->rec.rate_hz("/" + dropped + "/image_raw/compressed"), 0.0);
  EXPECT_GT(fx->rec.rate_hz("/pose"), kMinFrameRateHz);
  EXPECT_LT(rms, 1.5 * kFusedRmsBoundM);
  const auto diags = fx->rec.diagnostics();
  bool camera_error = false, triangulator_names_it = false;
  for (const auto& [name, s] : diags) {
    if (name.find(dropped + "/mjpeg_camera") != std::string::npos)
      camera_error = s.level == diagnostic_msgs::DiagnosticStatus::ERROR;
    if (name.find("triangulator") != std::string::npos)
      triangulator_names_it =
          value_of(s, "cameras without observations") == dropped && s.level == diagnostic_msgs::DiagnosticStatus::WARN;
  }
  EXPECT_TRUE(camera_error) << dropped << "'s mjpeg_camera should report ERROR (no frames)";
  EXPECT_TRUE(triangulator_names_it);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_pipeline_test");
  Fixture f;
  fx = &f;
  const int rc = RUN_ALL_TESTS();
  fx = nullptr;
  return rc;
}
