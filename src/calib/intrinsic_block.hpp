// The camera intrinsics as one Ceres parameter block, shared by the joint refinement
// (bundle_adjustment.cpp) and the rig solver: fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6, OpenCV's order
// (the rational terms are zero for plumb_bob), and the projection of a normalized point through it.
#pragma once

#include "multicam_localization/camera/camera_info.hpp"

#include <array>

namespace mcl::calib::detail {

constexpr int kIntrinsicBlockSize = 12;
using IntrinsicBlock = std::array<double, kIntrinsicBlockSize>;

/// OpenCV's distortion (plumb_bob or rational_polynomial) then K: the pixel of the normalized
/// camera point (x, y) = (X/Z, Y/Z), for Ceres' autodiff.
template <typename T>
void project_normalized(const T* k, const T& x, const T& y, T* pixel) {
  const T r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const T radial = (T(1) + k[4] * r2 + k[5] * r4 + k[8] * r6) / (T(1) + k[9] * r2 + k[10] * r4 + k[11] * r6);
  const T xd = x * radial + T(2) * k[6] * x * y + k[7] * (r2 + T(2) * x * x);
  const T yd = y * radial + k[6] * (r2 + T(2) * y * y) + T(2) * k[7] * x * y;
  pixel[0] = k[0] * xd + k[2];
  pixel[1] = k[1] * yd + k[3];
}

/// The block of a calibration: K's focal lengths and centre, then D (k1 k2 p1 p2 [k3 [k4 k5 k6]]).
inline IntrinsicBlock intrinsic_block(const camera::CameraCalibration& c) {
  IntrinsicBlock k{};
  k[0] = c.K(0, 0), k[1] = c.K(1, 1), k[2] = c.K(0, 2), k[3] = c.K(1, 2);
  for (size_t i = 0; i < c.D.size() && i < 8; ++i) k[4 + i] = c.D[i];
  return k;
}

/// Writes the block back into K and D (D keeps its length); P is left to the caller.
inline void set_from_intrinsic_block(const IntrinsicBlock& k, camera::CameraCalibration& c) {
  c.K(0, 0) = k[0], c.K(1, 1) = k[1], c.K(0, 2) = k[2], c.K(1, 2) = k[3];
  for (size_t i = 0; i < c.D.size() && i < 8; ++i) c.D[i] = k[4 + i];
}

}  // namespace mcl::calib::detail
