#include "multicam_localization/sim/truth.hpp"

namespace mcl::sim {

namespace {

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Every camera: its calibration and T_map_camera.
nlohmann::json cameras_json(const Lab& lab) {
  nlohmann::json cams = nlohmann::json::array();
  for (int i = 0; i < lab.num_cameras(); ++i) {
    const auto& cal = lab.calibration(i);
    nlohmann::json K = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) K.push_back(cal.K(r, c));
    }
    cams.push_back({{"name", cal.camera_name},
                    {"frame_id", cal.camera_name + "_optical"},
                    {"width", cal.width},
                    {"height", cal.height},
                    {"K", K},
                    {"distortion_model", cal.distortion_model},
                    {"D", cal.D},
                    {"T_map_camera", transform_json(lab.T_map_camera(i))}});
  }
  return cams;
}

// Every floor tag: its size, centre, corners and T_map_tag.
nlohmann::json tags_json(const Lab& lab) {
  nlohmann::json tags = nlohmann::json::array();
  for (const auto& t : lab.tags()) {
    nlohmann::json tc = nlohmann::json::array();
    for (const auto& c : t.corners_m) tc.push_back(vec(c));
    tags.push_back({{"id", t.id},
                    {"family", "tag36h11"},
                    {"size_m", t.size_m},
                    {"centre_m", vec(t.centre_m)},
                    {"corners_m", tc},
                    {"T_map_tag", transform_json(t.T_map_tag)}});
  }
  return tags;
}

}  // namespace

nlohmann::json transform_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  nlohmann::json m = nlohmann::json::array();
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m.push_back(M(r, c));
  }
  return {{"translation", vec(T.translation())}, {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}}, {"matrix", m}};
}

nlohmann::json static_truth_json(const Lab& lab) {
  const LabParams& cfg = lab.config();
  const nlohmann::json cams = cameras_json(lab);
  nlohmann::json refs = nlohmann::json::array();
  for (const auto& p : lab.reference_points()) refs.push_back({{"id", p.id}, {"position_m", vec(p.position_m)}});
  nlohmann::json corners = nlohmann::json::array();
  for (const auto& c : lab.board_corners()) corners.push_back(vec(c));
  const nlohmann::json tags = tags_json(lab);
  nlohmann::json boxes = nlohmann::json::array();
  for (const auto& b : cfg.obstacles) {
    boxes.push_back(
        {{"centre_m", {b.centre_m.x(), b.centre_m.y()}}, {"yaw_rad", b.yaw_rad}, {"size_m", vec(b.size_m)}});
  }
  const auto& r = cfg.robot;
  return {{"seed", lab.seed()},
          {"frame", "map"},
          {"floor",
           {{"min_m", {cfg.floor_min_m.x(), cfg.floor_min_m.y()}},
            {"size_m", {cfg.floor_size_m.x(), cfg.floor_size_m.y()}}}},
          {"cameras", cams},
          {"reference_points", refs},
          {"reference_point_radius_m", cfg.reference_point_radius_m},
          {"board",
           {{"enabled", cfg.board.enabled},
            {"cols", cfg.board.cols},
            {"rows", cfg.board.rows},
            {"square_size_m", cfg.board.square_size_m},
            {"corners_m", corners}}},
          {"tags", tags},
          {"obstacles", boxes},
          {"robot",
           {{"ticks_per_rev", r.drive.ticks_per_rev},
            {"wheel_radius_m", r.drive.wheel_radius_m},
            {"axle_length_m", r.drive.axle_length_m},
            {"invert_left", r.drive.invert_left},
            {"invert_right", r.drive.invert_right},
            {"marker_height_m", r.marker_height_m()},
            {"marker_radius_m", r.marker_radius_m()},
            {"loop_period_s", lab.robot().loop_period_s()}}}};
}

nlohmann::json frame_truth_json(const Lab& lab, double t) {
  const RobotState s = lab.robot().state(t);
  const WheelTicks ticks = lab.wheel_ticks(t);
  nlohmann::json visible = nlohmann::json::array();
  nlohmann::json pixels = nlohmann::json::array();
  const Eigen::Vector3d marker = lab.marker_position(t);
  for (int i = 0; i < lab.num_cameras(); ++i) {
    visible.push_back(lab.marker_visible(i, t));
    const auto uv = lab.project(i, marker);
    pixels.push_back(uv ? nlohmann::json{uv->x(), uv->y()} : nlohmann::json(nullptr));
  }
  return {{"t_s", t},
          {"base_pose", {{"x_m", s.pose.x_m}, {"y_m", s.pose.y_m}, {"yaw_rad", s.pose.yaw_rad}}},
          {"T_map_base", transform_json(lab.T_map_base(t))},
          {"twist", {{"v_mps", s.v_mps}, {"w_radps", s.w_radps}}},
          {"marker_m", vec(marker)},
          {"wheel_ticks", {{"left", ticks.left}, {"right", ticks.right}}},
          {"marker_visible", visible},
          {"marker_px", pixels}};
}

}  // namespace mcl::sim
