#include "multicam_localization/geometry/marker_offset.hpp"

namespace mcl::geometry {

PositionWithCovariance base_below_marker(const Eigen::Vector3d& marker_map, const Eigen::Matrix3d& covariance_m2,
                                         const Eigen::Vector3d& t_base_marker) {
  PositionWithCovariance base;
  base.covariance_m2 = covariance_m2;
  const double r2 = t_base_marker.head<2>().squaredNorm();
  base.covariance_m2(0, 0) += r2 / 2;
  base.covariance_m2(1, 1) += r2 / 2;
  base.position_m = marker_map - Eigen::Vector3d(0, 0, t_base_marker.z());
  return base;
}

}  // namespace mcl::geometry
