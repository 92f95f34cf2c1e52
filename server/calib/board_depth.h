// The depth image around a board view, and the board's corners and surface lifted through it
// into the station's depth frame (thesis §3.3): the 3D input of the pairwise methods and the
// depth-to-plane residuals of the network refinement.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/core/types.h"

namespace hair::calib {

// A rectangle of one depth image, in its own counts (0 = no reading).
struct DepthPatch {
  int x0 = 0, y0 = 0, width = 0, height = 0;
  double unit_m = 0.25e-3;
  std::vector<uint16_t> data;
  bool empty() const { return data.empty(); }
  // Metres at full-image pixel (u, v); 0 outside the patch or without a reading.
  double At(int u, int v) const {
    if (u < x0 || v < y0 || u >= x0 + width || v >= y0 + height) return 0;
    return data[size_t(v - y0) * size_t(width) + size_t(u - x0)] * unit_m;
  }
};

// The least-squares plane through points: their centroid and the unit normal (its sign is
// arbitrary). False when they are fewer than 3 or on a line.
bool FitPlane(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* centre, Eigen::Vector3d* normal);

// Corners found in the IR image, moved into the depth image by the IR-to-depth offset (depth
// pixel = IR pixel - offset) and lifted: a least-squares plane through the depth readings within
// `radius_px` of each corner, intersected with the corner's ray. A corner with readings in under
// half its window around it is empty.
std::vector<std::optional<Eigen::Vector3d>> LiftCorners(const DepthPatch& depth, const Intrinsics& depth_k,
                                                        const std::vector<Eigen::Vector2d>& ir_corners, const Eigen::Vector2d& ir_to_depth_offset_px,
                                                        int radius_px = 4);

// Depth readings on the board: every `step_px`-th pixel inside the quadrilateral of the outer
// corners (IR pixels, moved by the offset), shrunk by `inset` of its size so that no reading from
// the board's edge or the background enters, as (u, v, z metres).
std::vector<Eigen::Vector3d> BoardSurfaceReadings(const DepthPatch& depth, const std::vector<Eigen::Vector2d>& ir_corners, int cols,
                                                  const Eigen::Vector2d& ir_to_depth_offset_px, int step_px = 10, double inset = 0.08);

}  // namespace hair::calib
