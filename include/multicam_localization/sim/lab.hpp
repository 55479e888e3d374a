// The simulated lab: renders what each fixed camera sees at time t (exact projection with the
// camera's lens distortion), encodes it as JPEG, and answers every ground-truth question (camera
// calibrations and poses, target coordinates, robot pose, marker position, wheel ticks).
//
// Rendering: the static scene (floor texture, walls, obstacles) is ray-cast once per camera at
// construction with s x s supersampling, through each pixel's exact undistorted ray; each frame
// copies that image, ray-casts the robot (base box, mast, marker sphere, so the sphere appears as
// its true projected conic, shaded Lambertian) with depth test against the static scene, adds
// sensor noise and optional motion blur. JPEG encoding uses TurboJPEG (libjpeg-turbo, 4:2:0,
// accurate DCT) through mcl::ingest::JpegEncoder. The same config and seed give byte-identical frames.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"
#include "multicam_localization/geometry/rigid_transform.hpp"
#include "multicam_localization/sim/lab_params.hpp"
#include "multicam_localization/sim/robot.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace mcl::sim {

struct TagTruth {
  int id = 0;
  double size_m = 0.0;
  Eigen::Vector3d centre_m;
  // Outer corners of the black square in map, in libapriltag's detection order (apriltag_detection
  // p[0..3]: counter-clockwise in the image as seen from above the floor, p[0] at the bitmap's
  // bottom-left).
  std::array<Eigen::Vector3d, 4> corners_m;
  geometry::Transform T_map_tag;  // tag frame: origin at the centre, z up out of the floor, x along the bitmap's rows
};

// One rendered rectified stereo pair from the robot.
struct StereoFrame {
  cv::Mat left_bgr, right_bgr;            // rectified BGR8
  cv::Mat left_depth_m;                   // CV_32F z-depth of the left image at pixel centres (infinity: nothing hit)
  camera::CameraCalibration left, right;  // R = I, P with the baseline (P_right(0,3) = -fx * baseline)
  geometry::Transform T_map_left_optical;
  geometry::Transform T_base_left_optical;
};

// Encodes a BGR8 image with TurboJPEG (4:2:0, accurate DCT; one mcl::ingest::JpegEncoder per thread).
// Throws std::invalid_argument for another image type or a quality outside 1..100.
std::vector<uint8_t> encode_jpeg_bgr(const cv::Mat& bgr, int quality);

class Lab {
 public:
  // Validates the config (std::invalid_argument with the reason) and pre-renders the static scene of
  // every camera (about 0.1-0.3 s per camera).
  Lab(LabParams config, uint64_t seed);
  ~Lab();
  Lab(const Lab&) = delete;
  Lab& operator=(const Lab&) = delete;

  /// The configuration, with camera_timing resolved at construction.
  const LabParams& config() const { return config_; }
  /// The seed every random draw of the lab derives from.
  uint64_t seed() const { return seed_; }
  /// The lab's camera count.
  int num_cameras() const { return static_cast<int>(config_.cameras.size()); }

  // ---- ground truth: cameras
  const std::string& camera_name(int camera) const;
  // K, D (plumb_bob), R = I, P = [K | 0], as a camera_info file carries them.
  const camera::CameraCalibration& calibration(int camera) const;
  // The camera's optical frame in map (p_map = T_map_camera * p_optical).
  const geometry::Transform& T_map_camera(int camera) const;
  // Projects a map point into the camera (with distortion); nullopt if behind the camera.
  std::optional<Eigen::Vector2d> project(int camera, const Eigen::Vector3d& p_map) const;

  // ---- ground truth: targets (map coordinates)
  const std::vector<ReferencePoint>& reference_points() const { return config_.reference_points; }
  // Inner corners, row-major (index = row * cols + col); empty when the board is disabled.
  std::vector<Eigen::Vector3d> board_corners() const;
  const std::vector<TagTruth>& tags() const { return tags_; }

  // ---- ground truth: robot
  DiffDriveRobot& robot() { return robot_; }
  const DiffDriveRobot& robot() const { return robot_; }
  geometry::Transform T_map_base(double t) const { return robot_.T_map_base(t); }
  Eigen::Vector3d marker_position(double t) const { return robot_.marker_in_map(t); }
  WheelTicks wheel_ticks(double t) const { return robot_.ticks(t); }
  // True when the marker's centre projects inside the image (with `margin_px`), the line of sight
  // to it is not blocked by the static scene (obstacles, static distractors), the robot's own body
  // or a walker of config().appearance, and the camera is not blinded by config().one_camera_stretch.
  bool marker_visible(int camera, double t, double margin_px = 0.0) const;

  // ---- camera timing (config().camera_timing, resolved from config().timing at construction)
  const std::vector<CameraTiming>& camera_timing() const { return config_.camera_timing; }
  // Frame `index` of `camera` (exposure, stamp it sends, arrival, dropped), drawn with the lab's seed.
  FrameEvent frame_event(int camera, int64_t index) const;
  // Every frame exposed in [t0_s, t1_s), by arrival (see mcl::sim::frame_schedule).
  std::vector<FrameEvent> frame_schedule(double t0_s, double t1_s) const;

  // ---- rendering
  // BGR8 frame of `camera` exposed at time t (seconds since start); without the robot while the
  // camera is blinded (config().one_camera_stretch). With config().appearance: its walkers, the
  // camera's gain and white balance at t, and a rolling shutter (row v exposed at
  // row_exposure_time(appearance, t, v, height)). Deterministic in (config, seed, camera, t).
  // Thread-safe (const; the robot may be commanded concurrently).
  cv::Mat render(int camera, double t) const;
  std::vector<uint8_t> render_jpeg(int camera, double t) const;
  std::vector<uint8_t> encode_jpeg(const cv::Mat& bgr) const {
    return encode_jpeg_bgr(bgr, config_.render.jpeg_quality);
  }
  // Noise-free static scene (no robot) and its per-pixel z-depth in the optical frame (CV_32F, m).
  const cv::Mat& static_image(int camera) const;
  const cv::Mat& static_depth(int camera) const;

  // ---- stereo pair on the robot; throws std::logic_error when config().stereo.enabled is false.
  // with_depth = false skips the truth depth (left_depth_m stays empty): what a publisher needs.
  // Thread-safe (const).
  StereoFrame render_stereo(double t, bool with_depth = true) const;

 private:
  struct CameraData;
  struct Scene;
  /// Camera `camera`'s rays and static scene. @throws std::out_of_range for an index outside the cameras.
  const CameraData& cam(int camera) const;
  // One camera's rays, static image and static depth, rendered from scene_.
  std::unique_ptr<CameraData> render_static_camera(const LabCamera& cc) const;
  // Rows row_lo..row_hi only (rolling shutter: each band at its own time).
  void draw_robot(const CameraData& c, const RobotState& state, cv::Mat& out, const cv::Mat& depth, int row_lo = 0,
                  int row_hi = std::numeric_limits<int>::max()) const;
  // The appearance's walkers (into out, their depth into depth), then the robot, for a frame whose
  // row 0 is exposed at t0 (later rows later with a rolling shutter).
  void draw_walkers(const CameraData& c, double t0, cv::Mat& out, cv::Mat& depth) const;
  void draw_dynamic(const CameraData& c, double t0, cv::Mat& out) const;
  /// One view of the robot's stereo pair (optical frame T_map_opt) into img, its z-depth into *depth unless null.
  void render_stereo_view(const camera::CameraCalibration& calib, const geometry::Transform& T_map_opt, cv::Mat& img,
                          cv::Mat* depth) const;

  LabParams config_;
  uint64_t seed_;
  DiffDriveRobot robot_;
  std::vector<TagTruth> tags_;
  std::unique_ptr<Scene> scene_;
  std::vector<std::unique_ptr<CameraData>> cameras_;
};

}  // namespace mcl::sim
