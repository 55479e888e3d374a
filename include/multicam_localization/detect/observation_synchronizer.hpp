// Approximate-time grouping of N cameras' ObservationSets, with motion compensation for cameras
// that do not expose together.
#pragma once

#include "multicam_localization/detect/observation.hpp"

#include <deque>
#include <optional>
#include <vector>

namespace mcl::detect {

// Approximate-time synchronizer for N cameras' detections. A group is the earliest pending message
// and every other camera's message within window_s of it; it is released as soon as all cameras
// contributed, or when a message newer than its stamp + max_delay_s arrives (then with the cameras
// that are missing). A message older than the last released group's stamp arrived too late for
// it: stale, discarded and counted.
//
// Cameras that do not expose together (free-running clocks) see a moving target at different
// instants; triangulating those views as one instant puts the fix where no camera saw the target.
// With motion compensation on (the default), every member later than the group's instant is moved
// back to it: each of its observations is interpolated linearly in the image between that camera's
// previous frame (at or before the instant, at most max_gap_s older) and this one, matched by label
// and class to the nearest previous observation. A member that cannot be interpolated (no previous
// frame, a gap, no match) leaves the group and is counted: views of different instants are never
// combined uncompensated. Stamps are first corrected by each camera's time offset (stamp - exposure,
// as the localizer estimates and saves it), so that the instants compared are exposures.
class ObservationSynchronizer {
 public:
  struct Group {
    double stamp_s = 0;                               // the group's instant: the earliest member's exposure
    std::vector<std::optional<ObservationSet>> sets;  // one slot per camera (at stamp_s when compensated)
    std::vector<double> member_stamps_s;              // each member's own exposure, before compensation (NaN: none)
    int missing = 0;
    int uncompensated = 0;  // members dropped because they could not be moved to stamp_s
  };
  struct Compensation {
    bool enabled = true;
    double tolerance_s = 1e-3;   // members this close to the group's instant are taken as they are
    double max_gap_s = 0.25;     // longest interval to interpolate over (2.5 frames at 10 fps)
    double max_match_px = 80.0;  // farthest an observation moves between a camera's two frames
  };
  /// Groups `cameras` cameras (indices 0..cameras-1); window_s and max_delay_s as above (s). Throws
  /// std::invalid_argument for cameras < 1 or a negative window_s or max_delay_s.
  ObservationSynchronizer(int cameras, double window_s, double max_delay_s);
  /// Replaces the motion compensation settings. Throws std::invalid_argument unless tolerance_s >= 0,
  /// max_gap_s > 0 and max_match_px > 0.
  void set_compensation(const Compensation& compensation);
  // Camera `camera`'s stamps are its exposures + offset_s (0 until set).
  void set_time_offset(int camera, double offset_s);
  // Returns false (and counts it) when the message is stale or the camera index is invalid.
  bool push(int camera, const ObservationSet& set);
  // Groups that are complete or timed out, oldest first.
  std::vector<Group> pop_ready();
  // Everything pending, as partial groups (end of an offline run).
  std::vector<Group> flush();
  // New timing for the groups still to be formed (runtime reconfiguration); pending messages stay.
  // Throws std::invalid_argument like the constructor.
  void set_timing(double window_s, double max_delay_s);
  long stale_count() const { return stale_; }
  long missing_count() const { return missing_; }  // camera slots empty in released groups
  long uncompensated_count() const { return uncompensated_; }

 private:
  /// Releases the earliest pending group when it is complete or timed out, or in any case with `force`;
  /// nullopt otherwise or when nothing is pending.
  std::optional<Group> next_group(bool force);
  // `set` (camera c, later than t_s) moved to t_s from the camera's previous frame; nullopt when it cannot be.
  std::optional<ObservationSet> compensated(int camera, const ObservationSet& set, double t_s) const;
  int cameras_;
  double window_s_, max_delay_s_;
  std::vector<std::deque<ObservationSet>> pending_;
  double newest_s_ = -1e300;
  double last_released_s_ = -1e300;
  long stale_ = 0;
  long missing_ = 0;
  long uncompensated_ = 0;
  Compensation compensation_;
  std::vector<double> offsets_s_;
  std::vector<std::optional<ObservationSet>> previous_;  // each camera's last released frame
};

}  // namespace mcl::detect
