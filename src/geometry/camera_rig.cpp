#include "multicam_localization/geometry/camera_rig.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace mcl::geometry {
namespace {

std::vector<double> numbers(const YAML::Node& node, const std::string& what, size_t expected) {
  if (!node || !node.IsSequence() || node.size() != expected)
    throw std::runtime_error(what + " must be a list of " + std::to_string(expected) + " numbers");
  std::vector<double> v;
  for (const auto& x : node) {
    try {
      v.push_back(x.as<double>());
    } catch (const YAML::Exception&) {
      throw std::runtime_error(what + " holds a non-number");
    }
    if (!std::isfinite(v.back())) throw std::runtime_error(what + " holds a non-finite number");
  }
  return v;
}

std::string join_path(const std::string& dir, const std::string& path) {
  if (path.empty() || path[0] == '/' || dir.empty()) return path;
  return dir + "/" + path;
}

}  // namespace

std::vector<RigCamera> parse_camera_rig_yaml(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("camera rig YAML does not parse: ") + e.what());
  }
  const YAML::Node cams = root["cameras"];
  if (!cams || !cams.IsSequence() || cams.size() == 0)
    throw std::runtime_error("camera rig YAML needs a non-empty list 'cameras' (see mcloc triangulate --help)");
  std::vector<RigCamera> rig;
  for (size_t i = 0; i < cams.size(); ++i) {
    const YAML::Node c = cams[i];
    std::string where = "camera rig YAML, cameras[" + std::to_string(i) + "]";
    if (!c["name"]) throw std::runtime_error(where + ": missing 'name'");
    RigCamera rc;
    rc.view.name = c["name"].as<std::string>();
    where += " (" + rc.view.name + ")";
    rc.frame_id = c["frame_id"] ? c["frame_id"].as<std::string>() : rc.view.name + "_optical";
    try {
      if (c["camera_info"]) {
        rc.calibration = camera::read_camera_info_file(join_path(base_dir, c["camera_info"].as<std::string>()));
      } else if (c["calibration"]) {
        YAML::Emitter out;
        out << c["calibration"];
        rc.calibration = camera::parse_camera_info_yaml(out.c_str());
      } else {
        throw std::runtime_error("needs 'camera_info' (a camera_info YAML path) or an inline 'calibration'");
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
    const std::string invalid = rc.calibration.validate();
    if (!invalid.empty()) throw std::runtime_error(where + ": calibration invalid: " + invalid);
    rc.view.camera = rc.calibration.pinhole();
    const YAML::Node pose = c["T_map_camera"];
    if (!pose) throw std::runtime_error(where + ": missing 'T_map_camera' {translation, rotation}");
    try {
      const auto t = numbers(pose["translation"], "translation", 3);
      const auto q = numbers(pose["rotation"], "rotation (quaternion x y z w)", 4);
      Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
      if (std::abs(quat.norm() - 1.0) > 1e-3)
        throw std::runtime_error("rotation quaternion is not unit (norm " + std::to_string(quat.norm()) + ")");
      rc.view.T_map_camera = make_transform(quat.normalized().toRotationMatrix(), {t[0], t[1], t[2]});
      if (c["pose_covariance"]) {
        const auto cov = numbers(c["pose_covariance"], "pose_covariance", 36);
        for (int r = 0; r < 6; ++r)
          for (int k = 0; k < 6; ++k) rc.view.pose_covariance(r, k) = cov[r * 6 + k];
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": T_map_camera: " + e.what());
    }
    rig.push_back(rc);
  }
  return rig;
}

std::vector<RigCamera> read_camera_rig_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read camera rig file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  const auto slash = path.find_last_of('/');
  return parse_camera_rig_yaml(ss.str(), slash == std::string::npos ? "." : path.substr(0, slash));
}

std::string camera_rig_to_yaml(const std::vector<RigCamera>& rig) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& rc : rig) {
    const Eigen::Quaterniond q(rc.view.T_map_camera.linear());
    const Eigen::Vector3d t = rc.view.T_map_camera.translation();
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << rc.view.name;
    out << YAML::Key << "frame_id" << YAML::Value << rc.frame_id;
    out << YAML::Key << "calibration" << YAML::Value << YAML::Load(camera::camera_info_to_yaml(rc.calibration));
    out << YAML::Key << "T_map_camera" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "translation" << YAML::Value << YAML::Flow << std::vector<double>{t.x(), t.y(), t.z()};
    out << YAML::Key << "rotation" << YAML::Value << YAML::Flow << std::vector<double>{q.x(), q.y(), q.z(), q.w()};
    out << YAML::EndMap;
    if (!rc.view.pose_covariance.isZero(0.0)) {
      std::vector<double> cov;
      for (int r = 0; r < 6; ++r)
        for (int k = 0; k < 6; ++k) cov.push_back(rc.view.pose_covariance(r, k));
      out << YAML::Key << "pose_covariance" << YAML::Value << YAML::Flow << cov;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void write_camera_rig_file(const std::string& path, const std::vector<RigCamera>& rig) {
  io::write_file_atomically(path, camera_rig_to_yaml(rig));
}

std::vector<CameraView> views_of(const std::vector<RigCamera>& rig) {
  std::vector<CameraView> views;
  for (const auto& rc : rig) views.push_back(rc.view);
  return views;
}

bool TargetSelector::matches(const detect::Observation& o) const {
  if (!class_name.empty() && o.class_name != class_name) return false;
  if (label && o.label != *label) return false;
  return true;
}

int find_camera(const std::vector<RigCamera>& rig, const detect::ObservationSet& set) {
  for (size_t i = 0; i < rig.size(); ++i)
    if (!set.camera_name.empty() && rig[i].view.name == set.camera_name) return static_cast<int>(i);
  for (size_t i = 0; i < rig.size(); ++i)
    if (!set.frame_id.empty() && rig[i].frame_id == set.frame_id) return static_cast<int>(i);
  return -1;
}

TriangulationResult fix_from_observation_sets(const std::vector<CameraView>& views,
                                              const std::vector<std::optional<detect::ObservationSet>>& sets,
                                              const TargetSelector& selector, const TriangulationOptions& options) {
  std::vector<std::vector<PixelObservation>> candidates(views.size());
  bool ambiguous = false;
  for (size_t i = 0; i < views.size() && i < sets.size(); ++i) {
    if (!sets[i]) continue;
    for (const auto& o : sets[i]->observations) {
      if (!selector.matches(o)) continue;
      PixelObservation p;
      p.camera = static_cast<int>(i);
      p.pixel = o.pixel;
      p.covariance_px2 = o.covariance_px2;
      candidates[i].push_back(p);
    }
    ambiguous = ambiguous || candidates[i].size() > 1;
  }
  std::vector<PixelObservation> chosen;
  if (ambiguous) {
    chosen = associate(views, candidates, options);
  } else {
    for (const auto& c : candidates)
      if (!c.empty()) chosen.push_back(c.front());
  }
  return triangulate(views, chosen, options);
}

ObservationSynchronizer::ObservationSynchronizer(int cameras, double window_s, double max_delay_s)
    : cameras_(cameras),
      window_s_(window_s),
      max_delay_s_(max_delay_s),
      pending_(std::max(0, cameras)),
      offsets_s_(std::max(0, cameras), 0.0),
      previous_(std::max(0, cameras)) {
  if (cameras <= 0) throw std::invalid_argument("ObservationSynchronizer needs at least one camera");
  if (!(window_s >= 0) || !(max_delay_s >= 0))
    throw std::invalid_argument("ObservationSynchronizer: window_s and max_delay_s must be >= 0");
}

void ObservationSynchronizer::set_timing(double window_s, double max_delay_s) {
  if (!(window_s >= 0) || !(max_delay_s >= 0))
    throw std::invalid_argument("ObservationSynchronizer: window_s and max_delay_s must be >= 0");
  window_s_ = window_s;
  max_delay_s_ = max_delay_s;
}

void ObservationSynchronizer::set_compensation(const Compensation& c) {
  if (!(c.tolerance_s >= 0.0) || !(c.max_gap_s > 0.0) || !(c.max_match_px > 0.0))
    throw std::invalid_argument(
        "ObservationSynchronizer: compensation needs tolerance_s >= 0, max_gap_s > 0, max_match_px > 0");
  compensation_ = c;
}

void ObservationSynchronizer::set_time_offset(int camera, double offset_s) {
  if (camera < 0 || camera >= cameras_ || !std::isfinite(offset_s) || std::abs(offset_s) > 10.0)
    throw std::invalid_argument("ObservationSynchronizer: time offset of camera " + std::to_string(camera) +
                                " must be finite and within 10 s");
  offsets_s_[camera] = offset_s;
}

bool ObservationSynchronizer::push(int camera, const detect::ObservationSet& set_in) {
  if (camera < 0 || camera >= cameras_ || !std::isfinite(set_in.stamp_s)) {
    ++stale_;
    return false;
  }
  detect::ObservationSet set = set_in;
  set.stamp_s -= offsets_s_[camera];  // the exposure
  if (set.stamp_s < last_released_s_) {
    ++stale_;
    return false;
  }
  auto& q = pending_[camera];
  // Keep each camera's queue sorted (messages of one camera normally arrive in order).
  auto it = std::upper_bound(q.begin(), q.end(), set.stamp_s,
                             [](double s, const detect::ObservationSet& m) { return s < m.stamp_s; });
  q.insert(it, set);
  newest_s_ = std::max(newest_s_, set.stamp_s);
  return true;
}

std::optional<detect::ObservationSet> ObservationSynchronizer::compensated(int camera,
                                                                           const detect::ObservationSet& set,
                                                                           double t_s) const {
  const auto& prev = previous_[camera];
  if (!prev || prev->stamp_s > t_s || set.stamp_s - prev->stamp_s > compensation_.max_gap_s ||
      !(set.stamp_s > prev->stamp_s))
    return std::nullopt;
  const double a = (t_s - prev->stamp_s) / (set.stamp_s - prev->stamp_s);  // 0 at prev, 1 at set
  detect::ObservationSet out = set;
  out.stamp_s = t_s;
  out.observations.clear();
  for (const auto& o : set.observations) {
    const detect::Observation* match = nullptr;
    double best = compensation_.max_match_px;
    for (const auto& p : prev->observations) {
      if (p.label != o.label || p.class_name != o.class_name) continue;
      const double d = (p.pixel - o.pixel).norm();
      if (d <= best) best = d, match = &p;
    }
    if (!match) continue;
    detect::Observation moved = o;
    moved.pixel = (1.0 - a) * match->pixel + a * o.pixel;
    // Independent detections: their weights squared (zero stays zero: "unknown, use the default").
    if (!o.covariance_px2.isZero() && !match->covariance_px2.isZero())
      moved.covariance_px2 = (1.0 - a) * (1.0 - a) * match->covariance_px2 + a * a * o.covariance_px2;
    moved.corners.clear();  // a point target: corners are not interpolated
    out.observations.push_back(moved);
  }
  if (out.observations.empty() && !set.observations.empty()) return std::nullopt;
  return out;
}

std::optional<ObservationSynchronizer::Group> ObservationSynchronizer::next_group(bool force) {
  double pivot = 1e300;
  for (const auto& q : pending_)
    if (!q.empty()) pivot = std::min(pivot, q.front().stamp_s);
  if (pivot == 1e300) return std::nullopt;
  Group g;
  g.stamp_s = pivot;
  g.sets.resize(cameras_);
  int present = 0;
  for (int c = 0; c < cameras_; ++c)
    if (!pending_[c].empty() && pending_[c].front().stamp_s <= pivot + window_s_) ++present;
  if (present < cameras_ && !force && newest_s_ <= pivot + max_delay_s_) return std::nullopt;
  g.member_stamps_s.assign(cameras_, std::numeric_limits<double>::quiet_NaN());
  for (int c = 0; c < cameras_; ++c) {
    if (!pending_[c].empty() && pending_[c].front().stamp_s <= pivot + window_s_) {
      const detect::ObservationSet set = pending_[c].front();
      pending_[c].pop_front();
      g.member_stamps_s[c] = set.stamp_s;
      if (!compensation_.enabled || set.stamp_s - pivot <= compensation_.tolerance_s) {
        g.sets[c] = set;
      } else if (auto moved = compensated(c, set, pivot)) {
        g.sets[c] = std::move(*moved);
      } else {
        ++g.uncompensated;
      }
      previous_[c] = set;
    } else {
      ++g.missing;
    }
  }
  missing_ += g.missing;
  uncompensated_ += g.uncompensated;
  last_released_s_ = std::max(last_released_s_, pivot);
  return g;
}

std::vector<ObservationSynchronizer::Group> ObservationSynchronizer::pop_ready() {
  std::vector<Group> out;
  while (auto g = next_group(false)) out.push_back(std::move(*g));
  return out;
}

std::vector<ObservationSynchronizer::Group> ObservationSynchronizer::flush() {
  std::vector<Group> out;
  while (auto g = next_group(true)) out.push_back(std::move(*g));
  return out;
}

TriangulationResult fix_sphere_from_observation_sets(const std::vector<CameraView>& views,
                                                     const std::vector<std::optional<detect::ObservationSet>>& sets,
                                                     const TargetSelector& selector,
                                                     const TriangulationOptions& options, double radius_m,
                                                     TriangulationResult* uncorrected) {
  const TriangulationResult first = fix_from_observation_sets(views, sets, selector, options);
  if (uncorrected) *uncorrected = first;
  if (!(radius_m > 0) || !first.ok) return first;
  auto corrected = sets;
  for (size_t c = 0; c < corrected.size() && c < views.size(); ++c) {
    if (!corrected[c]) continue;
    const Eigen::Vector2d offset =
        sphere_centroid_offset_px(views[c].camera, invert(views[c].T_map_camera) * first.position_map, radius_m);
    for (auto& o : corrected[c]->observations)
      if (selector.matches(o)) o.pixel -= offset;
  }
  return fix_from_observation_sets(views, corrected, selector, options);
}

}  // namespace mcl::geometry
