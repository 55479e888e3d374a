// From detector output to a fix: which detections are the target, and the triangulated fix of one
// synchronized group of ObservationSets (one per camera), shared by mcloc and the triangulator node.
#pragma once

#include "multicam_localization/detect/observation.hpp"
#include "multicam_localization/geometry/camera_rig.hpp"
#include "multicam_localization/geometry/triangulation.hpp"

#include <optional>
#include <string>
#include <vector>

namespace mcl::detect {

// Which detections are the target: empty class_name / no label = any.
struct TargetSelector {
  std::string class_name;
  std::optional<int> label;
  /// Whether `o` has the selected class_name and label (an empty or unset one matches any).
  bool matches(const Observation& o) const;
};

// Index of the rig camera an ObservationSet comes from (camera_name, else frame_id); -1 if none.
int find_camera(const std::vector<geometry::RigCamera>& rig, const ObservationSet& set);

// One fix from one synchronized group: sets[i] belongs to views[i] (nullopt = no message from that
// camera). Candidates matching the selector are collected per camera; a camera with several is
// resolved by geometry::associate(). Detection covariances are used as given (zero = options' default).
geometry::TriangulationResult fix_from_observation_sets(const std::vector<geometry::CameraView>& views,
                                                        const std::vector<std::optional<ObservationSet>>& sets,
                                                        const TargetSelector& selector,
                                                        const geometry::TriangulationOptions& options);

// The same for a spherical target of radius_m (the robot's coloured head): a first fix, then every
// candidate's centroid moved by -sphere_centroid_offset_px at that estimate (its blob is the
// ellipse whose centre is pushed outwards from the projected centre), and the fix again. With
// radius_m <= 0 or no first fix, the plain fix. `uncorrected`, when given, receives the first fix.
geometry::TriangulationResult fix_sphere_from_observation_sets(const std::vector<geometry::CameraView>& views,
                                                               const std::vector<std::optional<ObservationSet>>& sets,
                                                               const TargetSelector& selector,
                                                               const geometry::TriangulationOptions& options,
                                                               double radius_m,
                                                               geometry::TriangulationResult* uncorrected = nullptr);

}  // namespace mcl::detect
