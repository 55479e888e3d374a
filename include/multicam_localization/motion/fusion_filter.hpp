// EKF over (x, y, yaw, v, w) in the map frame, fusing wheel odometry with camera position fixes.
//
// Prediction: odometry samples (the odom -> base_link pose, cumulative) drive the state: the step
// between the odometry pose at the state's time and the new sample is applied in the body frame
// with the wheel noise model of RobotParams (the same one the wheel odometry publishes), and
// v, w are re-estimated from the samples. Between or past odometry samples the filter
// interpolates (late fixes) or extrapolates at constant (v, w) with a random-walk acceleration noise.
//
// Updates: marker position fixes (3D point in map with its 3x3 covariance, as the triangulator
// publishes) constrain base_link through the static base_link -> marker offset; z carries no state
// information (planar robot) but is part of the Mahalanobis gate. Optional yaw fixes.
// Camera observations (add_camera_observation): one camera's blob centroid of the marker, used at
// that frame's own instant as a projection update of the marker point predicted from the state
// there (tightly coupled: no triangulation, so cameras that expose at different instants, or one
// camera alone, still constrain the pose). Each camera's time offset (stamp - exposure) is part of
// the state (a random walk, as OpenVINS estimates the camera-IMU offset): the observation is placed
// at stamp - offset and its Jacobian holds -u, the marker's image velocity, for the offset, so the
// odometry's clock is the reference and the offsets' correlations with the pose are kept. The
// stamps' jitter (receipt stamps) is estimated per camera from the innovations along u and added
// to the pixel covariance. While the yaw is unknown an observation becomes a single-view fix (the
// ray meets the marker's height plane) for the start-up rules below.
//
// Wheel scales (estimate_wheel_scale): each odometry step is re-made from the wheel travels it
// implies, each scaled by (1 + s_wheel); s_left and s_right are states (a random walk per metre of
// wheel travel, RobotParams::noise), so the systematic part of the wheel error is estimated, as the
// cameras see the robot drive, and only the random rest (random_slip_variance_m2_per_m) is process
// noise. Without them the random-walk slip model has to cover a scale error that is constant over
// metres: too much noise per short step (the fused covariance several times too large) and too
// little over a stretch without cameras.
//
// State: (x, y, yaw, v, w, s_left, s_right, offset_1 .. offset_N) for the N cameras added so far.
//
// Late and out-of-order measurements (robot_localization's smooth_lagged_data): every measurement
// is kept for history_length_s with the filter state after it; a measurement older than the
// newest is inserted, the state before it is restored and everything after it is re-applied.
// Time going backwards by more than time_jump_tolerance_s (a rosbag loop) resets the filter.
#pragma once

#include "multicam_localization/motion/camera_observation.hpp"
#include "multicam_localization/motion/diff_drive_odometry.hpp"
#include "multicam_localization/motion/robot_params.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace mcl::motion {

using Vector5d = Eigen::Matrix<double, 5, 1>;
using Matrix5d = Eigen::Matrix<double, 5, 5>;

struct FusionParams {
  RobotParams robot;                   // wheel noise model, axle length, base_link -> marker offset
  double history_length_s = 2.0;       // how late a measurement may arrive and still be used
  double mahalanobis_threshold = 4.0;  // reject fixes with sqrt(r^T S^-1 r) above it (<= 0: no gate)
  double time_jump_tolerance_s = 0.5;  // backwards jumps larger than this reset the filter
  double accel_noise_mps2 = 0.5;       // std of the linear acceleration (extrapolation, v random walk)
  double angular_accel_noise_radps2 = 1.0;
  double min_step_variance_m2 = 1e-8;  // floor on the per-step odometry variance (numerics)
  double initial_yaw_rad = 0.0;        // yaw used when the first fix initializes the filter
  double initial_yaw_std_rad = 3.14;   // unknown until the motion gives it (yaw_from_motion_baseline_m)
  // Fixes whose z variance is below this carry no height information (fixed-height triangulation
  // publishes the configured height with a zero or token variance): their z stays out of the gate.
  double min_height_variance_m2 = 1e-6;
  // This many outlier rejections in a row (consistent fixes the state disagrees with, e.g. the
  // first fix came through a stale camera calibration) re-initialize the position from the newest
  // fix, keeping the yaw estimate. 0: never.
  int reinitialize_after_rejections = 20;
  // Started from a fix, the yaw is only a guess (initial_yaw_rad): once the marker has moved this far
  // in the odometry, the filter restarts with the yaw of the map -> odom rotation fitted to every fix
  // since the start (weighted by each fix's covariance, outliers dropped) + the odometry yaw. An EKF
  // cannot linearize its way out of a large yaw error. 0: keep the guess.
  double yaw_from_motion_baseline_m = 0.1;
  // For this long after a start or restart from a fix (not set_pose) the time offsets are held (as
  // consider states: used, not updated). The start's position error would otherwise be taken for an
  // offset all cameras share, which is only weakly observable (it shows where the velocity changes)
  // and slow to leave again. Holding only the offsets' mean is not enough: a receipt-stamped camera's
  // offset has far to go from its prior (latency plus processing), and with the mean held the
  // others moved the other way (docs/time-sync.md).
  double time_offset_hold_s = 5.0;
  // Estimate each wheel's scale error (see above); false: no scale states, and the whole wheel
  // error (slip_variance_m2_per_m) is the random walk of the prediction.
  bool estimate_wheel_scale = true;
  // (v, w) are measured over at least this much odometry time. A wheel driver that stalls and then
  // delivers its backlog sends samples ~0.1 ms apart, and the velocity over one such gap is tick
  // quantization and tick noise: used for the projections' image velocity and the extrapolation, it
  // biased every camera's time offset by about -13 ms in the recorded demo (docs/time-sync.md).
  double min_velocity_interval_s = 0.01;
  // Per camera: the scale on the detector's pixel covariance, estimated from the innovations.
  PixelNoiseParams pixel_noise;
};

// Per camera, for add_camera_observation.
struct CameraFusionStats {
  uint64_t received = 0;
  uint64_t accepted = 0;          // projection updates (and single-view fixes while starting)
  uint64_t rejected_outlier = 0;  // failed the Mahalanobis gate
  uint64_t rejected_too_old = 0;
  uint64_t rejected_invalid = 0;  // non-finite, bad covariance, marker behind the camera
  double last_mahalanobis = 0.0;
};

struct FusionStats {
  uint64_t odometry_samples = 0;
  uint64_t fixes_received = 0;
  uint64_t fixes_accepted = 0;
  uint64_t fixes_rejected_outlier = 0;
  uint64_t fixes_rejected_too_old = 0;
  uint64_t fixes_rejected_invalid = 0;
  uint64_t late_measurements = 0;    // inserted into the history and re-applied
  uint64_t resets = 0;               // time jumps backwards
  uint64_t reinitializations = 0;    // after reinitialize_after_rejections outliers in a row
  uint64_t yaw_initializations = 0;  // yaw taken from the motion (yaw_from_motion_baseline_m)
  double last_mahalanobis = 0.0;
  std::string last_warning;
};

class FusionFilter {
 public:
  enum class FixResult { kAccepted, kInitialized, kRejectedOutlier, kRejectedTooOld, kRejectedInvalid };

  /// An uninitialized filter without cameras.
  /// @throws std::invalid_argument naming what in config is out of range.
  explicit FusionFilter(const FusionParams& config);

  // (Re)initializes the base_link pose in map at time t (covariance of x, y, yaw); clears the history.
  void set_pose(double t, const Pose2D& map_base, const Eigen::Matrix3d& covariance);
  // Forgets everything (uninitialized).
  void reset();

  // odom -> base_link at time t (the wheel odometry's cumulative pose). Returns false when it was
  // not used (older than the history, or caused a reset: see stats().last_warning).
  bool add_odometry(double t, const Pose2D& odom_base);
  // Marker position in map with its covariance. use_z: include the height residual in the gate
  // (ignored when covariance(2, 2) < min_height_variance_m2).
  FixResult add_position_fix(double t, const Eigen::Vector3d& p_map_marker, const Eigen::Matrix3d& covariance,
                             bool use_z = true);
  FixResult add_yaw_fix(double t, double yaw_rad, double variance_rad2);

  // Registers a calibrated camera (or replaces the one of the same name, keeping its time offset
  // estimate); returns its index for add_camera_observation.
  int add_camera(const CameraModel& camera, const TimeOffsetParams& timing = {});
  // -1 when unknown.
  int camera_index(const std::string& name) const;
  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  const CameraModel& camera(int index) const { return cameras_.at(static_cast<size_t>(index)).model; }
  // The marker's blob centroid seen by camera `index` in the frame stamped stamp_s (the camera's
  // stamp: its own clock, or the receipt time), with its covariance in px^2.
  FixResult add_camera_observation(int index, double stamp_s, const Eigen::Vector2d& pixel,
                                   const Eigen::Matrix2d& covariance_px2);
  // Where camera `index` should see the marker at the newest state (to pick among candidates);
  // nullopt before initialization or when the marker is behind the camera.
  std::optional<Eigen::Vector2d> predicted_pixel(int index) const;
  // Camera `index`'s time offset (stamp - exposure) and its standard deviation, at the newest
  // state (the configured start value before initialization), and the estimated stamp jitter.
  double time_offset_s(int index) const;
  double time_offset_std_s(int index) const;
  double stamp_jitter_s(int index) const { return cameras_.at(static_cast<size_t>(index)).jitter.jitter_s(); }
  // The scale the filter applies to camera `index`'s pixel covariances (1 until estimated).
  double pixel_noise_scale(int index) const { return cameras_.at(static_cast<size_t>(index)).noise.scale(); }
  const CameraFusionStats& camera_stats(int index) const { return cameras_.at(static_cast<size_t>(index)).stats; }
  // For the node: the clock read now_s. A jump backwards beyond the tolerance resets the filter.
  // Returns true when it did.
  bool check_clock(double now_s);

  /// True while the filter has a state: from the first fix or set_pose until a reset.
  bool initialized() const { return !history_.empty(); }
  // The wheels' scale errors (s_left, s_right: travelled / measured - 1) and their covariance.
  Eigen::Vector2d wheel_scale_errors() const;
  Eigen::Matrix2d wheel_scale_covariance() const;
  // Time, state and covariance (of x, y, yaw, v, w) after the newest measurement.
  double time() const;
  Vector5d state() const;
  Matrix5d covariance() const;
  Pose2D map_base() const;
  Eigen::Matrix3d pose_covariance() const;  // of (x, y, yaw)
  // odom -> base_link at the state's time (interpolated from the odometry samples).
  Pose2D odom_base() const;
  // map -> odom = map -> base_link (+) (odom -> base_link)^-1, both at the state's time.
  Pose2D map_odom() const;
  const FusionStats& stats() const { return stats_; }
  const FusionParams& config() const { return config_; }

 private:
  enum class Kind { kOdometry, kPosition, kYaw, kSetPose, kProjection };
  struct Measurement {
    Kind kind;
    double t;
    Pose2D odom;        // kOdometry; kSetPose: the pose
    Eigen::Vector3d z;  // kPosition: point; kYaw: z[0]; kProjection: pixel in z.head(2)
    Eigen::Matrix3d R;  // kPosition: 3x3; kYaw: R(0,0); kSetPose: 3x3; kProjection: 2x2 px^2
    bool use_z = true;
    int camera = -1;                     // kProjection
    double offset_at_insertion_s = 0.0;  // kProjection: t = stamp - this
  };
  // What apply() saw of a measurement: for the gate's statistics and the time offsets.
  struct Innovation {
    double mahalanobis = 0.0;
    Eigen::Vector2d r_px = Eigen::Vector2d::Zero();            // kProjection
    Eigen::Matrix2d S_px2 = Eigen::Matrix2d::Zero();           // kProjection, without the jitter term
    Eigen::Matrix2d S_state_px2 = Eigen::Matrix2d::Zero();     // H P H^T
    Eigen::Matrix2d R_detector_px2 = Eigen::Matrix2d::Zero();  // the detector's, unscaled
    Eigen::Vector2d u_px_per_s = Eigen::Vector2d::Zero();
    bool projected = false;
  };
  struct CameraEntry {
    CameraModel model;
    TimeOffsetParams timing;
    StampJitterEstimator jitter;
    PixelNoiseScaleEstimator noise;
    CameraFusionStats stats;
  };
  struct Snapshot {
    double t;
    Eigen::VectorXd x;  // kFirstOffset + number of cameras
    // Started from a fix: the time offsets are held until then (time_offset_hold_s after the start).
    double hold_offsets_until_t = -1e300;
    Eigen::MatrixXd P;
    Pose2D odom_ref;                       // odom -> base_link at time t
    std::optional<Measurement> last_odom;  // newest odometry sample applied
    // The sample (v, w) are measured from: at least min_velocity_interval_s before the newest.
    std::optional<Measurement> velocity_ref;
  };
  struct Entry {
    Measurement m;
    Snapshot after;
  };

  /// Applies m to s: an odometry step, or the prediction to m.t and the gated update. next_index: the history
  /// entry after m (its odometry interpolates the prediction). Fills *innovation when given.
  FixResult apply(const Measurement& m, Snapshot& s, size_t next_index, Innovation* innovation = nullptr) const;
  /// An odometry sample applied to s: the step from s's odometry reference, (v, w), the offsets' random walk.
  FixResult apply_odometry(const Measurement& m, Snapshot& s) const;
  /// The position fix's H, residual and covariance at snapshot s (n = 3 with the height, else 2 rows).
  void linearize_position(const Measurement& m, const Snapshot& s, int n, Eigen::MatrixXd& H, Eigen::VectorXd& r,
                          Eigen::MatrixXd& R) const;
  /// The Mahalanobis gate (into seen.mahalanobis), then the Kalman update of s in Joseph form.
  FixResult gated_update(const Measurement& m, Snapshot& s, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                         const Eigen::MatrixXd& R, Innovation& seen) const;
  // A snapshot at t sized for every camera, pose zero, the offsets (and their covariance) carried
  // over from the newest state, or the cameras' start values.
  Snapshot fresh_snapshot(double t) const;
  // Random walk of the time offsets over dt.
  void diffuse_offsets(Snapshot& s, double dt) const;
  // (v, w) and their covariance from the odometry between two samples; false (s unchanged) when
  // they are less than min_velocity_interval_s apart.
  bool measure_velocity(Snapshot& s, const Measurement& from, const Measurement& to) const;
  void hold_offsets(Eigen::MatrixXd& K) const;
  // The projection update's H (2x5), residual and covariances at snapshot s; false when the marker
  // is not in front of the camera.
  bool linearize_projection(const Measurement& m, const Snapshot& s, Eigen::MatrixXd& H, Eigen::VectorXd& r,
                            Eigen::MatrixXd& R, Innovation& innovation) const;
  /// add_position_fix's first fix: the filter starts from it with the configured yaw guess.
  FixResult start_from_first_fix(const Measurement& m);
  /// add_position_fix while the yaw is unknown: the yaw from the motion, or the position re-seeded from the track.
  FixResult reseed_while_yaw_unknown(const Measurement& m);
  /// add_position_fix's gated update; reinitialize_after_rejections outliers in a row restart from the fix.
  FixResult insert_gated_fix(const Measurement& m);
  /// Restarts from the fix with the newest yaw (its variance at least the initial one), the yaw to be re-learnt.
  void restart_keeping_yaw_estimate(const Measurement& fix);
  /// A camera observation while starting (or the yaw is unknown): as its single-view position fix.
  FixResult add_single_view_fix(int index, double t, const Eigen::Vector2d& pixel,
                                const Eigen::Matrix2d& covariance_px2);
  /// After too many gated-out observations: restarts from this view's single-view fix; false when it has none.
  bool restart_from_view(int index, double t, const Eigen::Vector2d& pixel, const Eigen::Matrix2d& covariance_px2);
  // A camera observation as a marker position fix from its single view (start-up, re-seeding).
  std::optional<Measurement> single_view_fix(int camera, double t, const Eigen::Vector2d& pixel,
                                             const Eigen::Matrix2d& covariance_px2) const;
  void predict_to(Snapshot& s, double t, size_t next_index) const;
  void apply_step(Snapshot& s, const Pose2D& step, double dt) const;
  FixResult insert(const Measurement& m);
  void prune();
  void initialize_from_fix(const Measurement& m, double yaw, double var_yaw, Snapshot& s) const;
  // The odometry samples known now (history or pending), oldest first.
  std::vector<Measurement> odometry_samples() const;
  // Starts a new history at s (time s.t): sets s's odometry reference from the samples at s.t, then
  // re-applies the samples newer than s.t.
  void restart_history(const Measurement& m, Snapshot s, const std::vector<Measurement>& odometry);
  // A new history from the fix alone (position from the fix, the given yaw and its variance), the
  // odometry re-applied after it; the rejection count starts over.
  void restart_from_fix(const Measurement& fix, double yaw, double var_yaw, const std::vector<Measurement>& odometry);
  // odom -> base_link interpolated at t from the samples (nullopt outside them).
  static std::optional<Pose2D> odometry_at(const std::vector<Measurement>& odometry, double t);
  // The speeds of base_link between samples at least min_interval_s apart (oldest first): a sample
  // closer than that to the previous reference is skipped, as in the (v, w) update.
  static std::vector<double> odometry_speeds_mps(const std::vector<Measurement>& odometry, double min_interval_s);
  // The marker's horizontal position for this base_link pose (in the pose's frame).
  Eigen::Vector2d marker_xy(const Pose2D& base) const;
  // The raw fixes since the start, with the odometry's marker position at each: the yaw comes from
  // the rotation that fits them all (fit_map_odom_yaw), not from two of them.
  struct YawSample {
    double t;
    Eigen::Vector2d map_marker, odom_marker;
    Eigen::Matrix2d covariance_m2;  // of the fix
  };
  // Yaw from the marker's motion seen by the fixes and by the odometry; restarts the filter when known.
  void try_yaw_from_motion(const Measurement& fix);
  // Weighted least squares of map = R(yaw) odom + translation over the samples (each fix with its
  // 2x2 covariance), the ones off by more than chi-square 2 dof 99.9 % dropped one by one; nullopt
  // when fewer than half of them (or than 3) remain.
  struct YawFit {
    double map_odom_yaw, variance_rad2;
    Eigen::Vector2d translation;  // map = R(yaw) odom + translation
    size_t inliers;
  };
  /// The fit above over `samples`; nullopt when too few inliers remain or the solve fails.
  static std::optional<YawFit> fit_map_odom_yaw(const std::vector<YawSample>& samples);
  /// The unweighted closed-form fit (centred point sets) into fit's yaw and translation: the Gauss-Newton start.
  static void closed_form_yaw_fit(const std::vector<YawSample>& samples, YawFit& fit);
  /// The used sample farthest beyond chi-square(2) 99.9 % from fit (weights W); samples.size() when none is.
  static size_t worst_yaw_outlier(const std::vector<YawSample>& samples, const std::vector<Eigen::Matrix2d>& W,
                                  const std::vector<char>& used, const YawFit& fit);
  // While the yaw is unknown: the fix combined with the fixes before it (start_track_), the
  // marker's motion since the previous one taken as noise of its length in an unknown direction
  // (the odometry knows how far the marker went, not where to in the map). A fix the track cannot
  // explain (chi-square, 2 dof, 99.9 %) is rejected (nullopt); reinitialize_after_rejections of
  // them in a row start the track over from the newest.
  std::optional<Measurement> track_start_fix(const Measurement& fix);

  // State layout: pose and velocities, the two wheel scales, then one time offset per camera.
  static constexpr long kScaleLeft = 5, kScaleRight = 6, kFirstOffset = 7;
  // The odometry step re-made with the wheel scales of s; its Jacobian on (s_left, s_right).
  Pose2D scaled_step(const Snapshot& s, const Pose2D& step, Eigen::Matrix<double, 3, 2>* J_scale) const;

  FusionParams config_;
  RobotParams step_noise_robot_;  // config_.robot with the slip the prediction adds per step
  std::vector<CameraEntry> cameras_;
  Innovation last_innovation_;
  std::deque<Entry> history_;  // sorted by time; front is the base state
  FusionStats stats_;
  int consecutive_rejections_ = 0;
  bool yaw_from_motion_pending_ = false;
  std::vector<YawSample> yaw_samples_;
  // The newest history_length_s of odometry, whatever the history holds. Before initialization it is
  // the odometry a late first fix starts from (the history begins at the fix's own time, with the
  // odometry interpolated there, and the newer samples are re-applied). Before the yaw each fix
  // re-seeds the history, and a fix older than the newest re-seed (another camera's latency) still
  // needs the odometry at its time for its yaw sample.
  std::deque<Measurement> recent_odom_;
  struct StartTrack {
    double t;
    Eigen::Vector2d map_marker, odom_marker;
    Eigen::Matrix2d covariance_m2;
    double beyond_m;     // how far the odometry_marker may be off: the fix was outside the odometry
    double speed_mps;    // the odometry's speed then
    int rejections = 0;  // views dropped in a row since
  };
  std::optional<StartTrack> start_track_;
  struct StartStep {
    Eigen::Vector2d map_m;  // the marker's step in map
    double direction_sd;    // its direction's standard deviation (rad; 1: the direction is unknown)
  };
  /// The marker's step in map for an odometry step, from the yaw fitted to the fixes before `fix`.
  StartStep start_track_step(const Eigen::Vector2d& odom_step, const Measurement& fix) const;
  std::optional<double> last_clock_;
  std::optional<double> newest_odom_t_;
};

}  // namespace mcl::motion
