#include "multicam_localization/detect/observation_fix.hpp"

namespace mcl::detect {

bool TargetSelector::matches(const Observation& o) const {
  if (!class_name.empty() && o.class_name != class_name) return false;
  if (label && o.label != *label) return false;
  return true;
}

int find_camera(const std::vector<geometry::RigCamera>& rig, const ObservationSet& set) {
  for (size_t i = 0; i < rig.size(); ++i)
    if (!set.camera_name.empty() && rig[i].view.name == set.camera_name) return static_cast<int>(i);
  for (size_t i = 0; i < rig.size(); ++i)
    if (!set.frame_id.empty() && rig[i].frame_id == set.frame_id) return static_cast<int>(i);
  return -1;
}

geometry::TriangulationResult fix_from_observation_sets(const std::vector<geometry::CameraView>& views,
                                                        const std::vector<std::optional<ObservationSet>>& sets,
                                                        const TargetSelector& selector,
                                                        const geometry::TriangulationOptions& options) {
  std::vector<std::vector<geometry::PixelObservation>> candidates(views.size());
  bool ambiguous = false;
  for (size_t i = 0; i < views.size() && i < sets.size(); ++i) {
    if (!sets[i]) continue;
    for (const auto& o : sets[i]->observations) {
      if (!selector.matches(o)) continue;
      geometry::PixelObservation p;
      p.camera = static_cast<int>(i);
      p.pixel = o.pixel;
      p.covariance_px2 = o.covariance_px2;
      candidates[i].push_back(p);
    }
    ambiguous = ambiguous || candidates[i].size() > 1;
  }
  std::vector<geometry::PixelObservation> chosen;
  if (ambiguous) {
    chosen = geometry::associate(views, candidates, options);
  } else {
    for (const auto& c : candidates)
      if (!c.empty()) chosen.push_back(c.front());
  }
  return geometry::triangulate(views, chosen, options);
}

geometry::TriangulationResult fix_sphere_from_observation_sets(const std::vector<geometry::CameraView>& views,
                                                               const std::vector<std::optional<ObservationSet>>& sets,
                                                               const TargetSelector& selector,
                                                               const geometry::TriangulationOptions& options,
                                                               double radius_m,
                                                               geometry::TriangulationResult* uncorrected) {
  const geometry::TriangulationResult first = fix_from_observation_sets(views, sets, selector, options);
  if (uncorrected) *uncorrected = first;
  if (!(radius_m > 0) || !first.ok) return first;
  auto corrected = sets;
  for (size_t c = 0; c < corrected.size() && c < views.size(); ++c) {
    if (!corrected[c]) continue;
    const Eigen::Vector2d offset = geometry::sphere_centroid_offset_px(
        views[c].camera, geometry::invert(views[c].T_map_camera) * first.position_map, radius_m);
    for (auto& o : corrected[c]->observations)
      if (selector.matches(o)) o.pixel -= offset;
  }
  return fix_from_observation_sets(views, corrected, selector, options);
}

}  // namespace mcl::detect
