#include "multicam_localization/calib/calib_files.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace mcl::calib {

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

YAML::Node load(const std::string& text, const std::string& what) {
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) throw std::runtime_error(what + ": expected a mapping at the top level");
    return root;
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(what + " does not parse: " + e.what());
  }
}

double finite(const YAML::Node& n, const std::string& what) {
  const double v = n.as<double>();
  if (!std::isfinite(v)) throw std::invalid_argument(what + " is not finite");
  return v;
}

Eigen::Vector3d vec3(const YAML::Node& n, const std::string& what) {
  if (!n || !n.IsSequence() || n.size() != 3) throw std::invalid_argument(what + " must be [x, y, z]");
  return {finite(n[0], what), finite(n[1], what), finite(n[2], what)};
}

}  // namespace

const Eigen::Vector3d& ReferencePoints::point(int id) const {
  for (size_t i = 0; i < ids.size(); ++i)
    if (ids[i] == id) return points_map[i];
  throw std::invalid_argument("reference point " + std::to_string(id) + " is not in the reference points file");
}

namespace {

std::vector<TagPose> parse_tags_node(const YAML::Node& list) {
  std::vector<TagPose> tags;
  try {
    if (!list.IsSequence()) throw std::invalid_argument("tag poses YAML: 'tags' must be a list");
    for (const auto& t : list) {
      TagPose tag;
      tag.id = t["id"].as<int>();
      for (const auto& other : tags) {
        if (other.id == tag.id) throw std::invalid_argument("tag " + std::to_string(tag.id) + " appears twice");
      }
      tag.size_m = t["size_m"].as<double>();
      if (!(tag.size_m > 0) || !std::isfinite(tag.size_m)) {
        throw std::invalid_argument("tag " + std::to_string(tag.id) + ": size_m must be > 0");
      }
      const Eigen::Vector3d pos = vec3(t["position"], "tag " + std::to_string(tag.id) + " position");
      const Eigen::Vector3d rpy = t["rpy"] ? vec3(t["rpy"], "tag rpy") : Eigen::Vector3d::Zero();
      tag.T_map_tag = geometry::make_transform(
          geometry::rotation_z(rpy.z()) * geometry::rotation_y(rpy.y()) * geometry::rotation_x(rpy.x()), pos);
      tags.push_back(tag);
    }
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("tag poses YAML: malformed value: ") + e.what());
  }
  return tags;
}

}  // namespace

ReferencePoints parse_reference_points_yaml(const std::string& text) {
  const YAML::Node root = load(text, "reference points YAML");
  ReferencePoints out;
  try {
    if (root["points"] && root["distances"]) {
      throw std::invalid_argument("reference points YAML: give either points (coordinates) or distances, not both");
    }
    if (root["points"]) {
      for (const auto& p : root["points"]) {
        const int id = p["id"] ? p["id"].as<int>() : static_cast<int>(out.ids.size()) + 1;
        if (std::find(out.ids.begin(), out.ids.end(), id) != out.ids.end()) {
          throw std::invalid_argument("reference point id " + std::to_string(id) + " appears twice");
        }
        out.ids.push_back(id);
        const std::string what = "reference point " + std::to_string(id);
        out.points_map.emplace_back(finite(p["x"], what + " x"), finite(p["y"], what + " y"),
                                    p["z"] ? finite(p["z"], what + " z") : 0.0);
      }
    } else if (root["distances"]) {
      const YAML::Node d = root["distances"];
      const int n = static_cast<int>(d.size());
      Eigen::MatrixXd D(n, n);
      for (int i = 0; i < n; ++i) {
        if (!d[i].IsSequence() || static_cast<int>(d[i].size()) != n) {
          throw std::invalid_argument("distances must be a square matrix: row " + std::to_string(i + 1) + " has " +
                                      std::to_string(d[i].size()) + " entries, expected " + std::to_string(n));
        }
        for (int j = 0; j < n; ++j) D(i, j) = d[i][j].as<double>();
      }
      std::vector<double> heights;
      if (root["heights"]) heights = root["heights"].as<std::vector<double>>();
      const auto fit = points_from_distance_matrix(D, heights);
      for (int i = 0; i < n; ++i) out.ids.push_back(i + 1);
      out.points_map = fit.points;
      out.from_distances = true;
      out.fit_rms_m = fit.rms_residual_m;
      out.fit_max_m = fit.max_residual_m;
    } else {
      throw std::invalid_argument("reference points YAML: needs 'points' (coordinates) or 'distances' (matrix)");
    }
    if (const YAML::Node b = root["board"]) {
      out.has_board = true;
      out.board.board.cols = b["cols"].as<int>();
      out.board.board.rows = b["rows"].as<int>();
      out.board.board.square_size_m = b["square_size_m"].as<double>();
      out.board.board.check();
      if (b["first_corner_offset_m"]) {
        const auto o = b["first_corner_offset_m"].as<std::vector<double>>();
        if (o.size() != 2) throw std::invalid_argument("board first_corner_offset_m must be [along 1->2, along 1->3]");
        out.board.first_corner_offset_m = {o[0], o[1]};
      }
    }
    if (root["tags"]) out.tags = parse_tags_node(root["tags"]);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("reference points YAML: malformed value: ") + e.what());
  }
  if (out.ids.size() < 3) throw std::invalid_argument("reference points YAML: needs at least 3 points");
  return out;
}

ReferencePoints read_reference_points_file(const std::string& path) {
  return parse_reference_points_yaml(read_file(path));
}

std::vector<TagPose> parse_tag_poses_yaml(const std::string& text) {
  const YAML::Node root = load(text, "tag poses YAML");
  if (!root["tags"] || !root["tags"].IsSequence()) throw std::invalid_argument("tag poses YAML: needs a 'tags' list");
  return parse_tags_node(root["tags"]);
}

std::vector<TagPose> read_tag_poses_file(const std::string& path) { return parse_tag_poses_yaml(read_file(path)); }

std::string extrinsics_to_yaml(const std::vector<geometry::RigCamera>& rig, const std::vector<ExtrinsicReport>& report,
                               const ReferenceFitReport& fit) {
  std::ostringstream out;
  out << "# map -> <camera>_optical from multicam_localization's extrinsic calibration (a camera rig file)\n";
  out << geometry::camera_rig_to_yaml(rig);
  out << std::setprecision(9);
  if (!report.empty()) {
    out << "\n# rms_px: reprojection RMS; centre_sd_m: predicted standard deviation of the camera centre\n";
    out << "calibration_report:\n";
    for (const auto& r : report) {
      out << "  - {camera: \"" << r.camera << "\", rms_px: " << r.rms_px << ", points: " << r.points << ", method: \""
          << r.method << "\", centre_sd_m: " << r.centre_sd_m << "}\n";
    }
  }
  out << "# RMS / largest residual of the measured distances against the reconstructed reference points\n";
  out << "reference_fit: {from_distances: " << (fit.from_distances ? "true" : "false") << ", rms_m: " << fit.rms_m
      << ", max_m: " << fit.max_m << "}\n";
  return out.str();
}

void write_extrinsics_file(const std::string& path, const std::vector<geometry::RigCamera>& rig,
                           const std::vector<ExtrinsicReport>& report, const ReferenceFitReport& fit) {
  io::write_file_atomically(path, extrinsics_to_yaml(rig, report, fit));
}

Association associate_reference_points(const std::vector<Eigen::Vector3d>& points_map,
                                       const std::vector<Eigen::Vector2d>& blobs,
                                       const camera::CameraCalibration& calib, double max_rms_px) {
  const size_t n = points_map.size(), m = blobs.size();
  if (n < 4)
    throw std::invalid_argument("need at least 4 reference points to number the blobs, got " + std::to_string(n));
  if (m < n) {
    throw std::invalid_argument("only " + std::to_string(m) + " blobs detected for " + std::to_string(n) +
                                " reference points: make every point visible or check the colour range");
  }
  if (n > 8 || m > 10) {
    throw std::invalid_argument("too many points/blobs to number automatically (" + std::to_string(n) + "/" +
                                std::to_string(m) + "): give the pixels of each point or restrict the blobs");
  }
  // Every injective map point -> blob: iterate permutations of the blob indices and use the first n.
  std::vector<int> perm(m);
  std::iota(perm.begin(), perm.end(), 0);
  PnpOptions quick;
  quick.refine_lm = false;
  double best = std::numeric_limits<double>::infinity(), second = best;
  std::vector<int> best_assign;
  std::vector<Eigen::Vector2d> px(n);
  do {
    // Permutations that differ only after position n give the same assignment: skip them.
    bool tail_sorted = std::is_sorted(perm.begin() + n, perm.end());
    if (!tail_sorted) continue;
    for (size_t i = 0; i < n; ++i) px[i] = blobs[perm[i]];
    double rms;
    try {
      rms = solve_pnp(points_map, px, calib, quick).rms_px;
    } catch (const std::exception&) {
      continue;
    }
    if (rms < best) {
      second = best;
      best = rms;
      best_assign.assign(perm.begin(), perm.begin() + n);
    } else if (rms < second) {
      second = rms;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  if (best_assign.empty()) throw std::runtime_error("no assignment of blobs to reference points gives a pose");
  if (best > max_rms_px) {
    throw std::runtime_error("the best numbering of the blobs reprojects at " + std::to_string(best) + " px (limit " +
                             std::to_string(max_rms_px) +
                             "): a blob is missing or spurious, or the intrinsics are wrong");
  }
  if (second < std::max(3.0 * best, best + 2.0)) {
    throw std::runtime_error("the reference point layout is ambiguous from this camera (two numberings fit: " +
                             std::to_string(best) + " px and " + std::to_string(second) +
                             " px): give the pixels by hand, colour the points, or make the layout asymmetric");
  }
  Association a;
  a.blob_of_point = best_assign;
  for (size_t i = 0; i < n; ++i) px[i] = blobs[best_assign[i]];
  a.pose = solve_pnp(points_map, px, calib);
  a.second_best_rms_px = second;
  return a;
}

}  // namespace mcl::calib
