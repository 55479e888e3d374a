// When velocity commands go quiet the simulated robot stops (it does not resume its script): the
// watchdog sim_lab runs on cmd_vel. Times in seconds on one clock (ROS time in the node).
#pragma once

namespace mcl::sim {

class CommandWatchdog {
 public:
  /// A watchdog that stops the robot more than timeout_s (s) after the last command.
  explicit CommandWatchdog(double timeout_s) : timeout_s_(timeout_s) {}
  // A command arrived at t.
  void commanded(double t) {
    last_s_ = t;
    commanded_ = true;
    stopped_ = false;
  }
  // True once, at the first check more than timeout_s after the last command; false before any
  // command and after the stop until the next one.
  bool should_stop(double t) {
    if (!commanded_ || stopped_ || !(t - last_s_ > timeout_s_)) return false;
    stopped_ = true;
    return true;
  }

 private:
  double timeout_s_;
  double last_s_ = 0.0;
  bool commanded_ = false, stopped_ = false;
};

}  // namespace mcl::sim
