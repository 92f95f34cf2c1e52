// Depth images to points, depth-to-colour registration (3.1)-(3.6) and the temporal filter (§3.2.2).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/types.h"

namespace hair {

// An organised cloud: one entry per pixel, valid[i] false where depth was 0.
struct OrganizedPoints {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> points;
  std::vector<uint8_t> valid;
};

// Back-projects every pixel of a depth image with the depth camera's intrinsics (3.1)-(3.3).
OrganizedPoints DepthToPoints(const Intrinsics& depth_intrinsics, const DepthImage& depth);

// (3.4)-(3.6): a depth-camera point to the colour pixel it maps to, through rgb_from_depth.
std::optional<Eigen::Vector2d> DepthPointToColorPixel(const Intrinsics& color_intrinsics, const RigidTransform& rgb_from_depth,
                                                      const Eigen::Vector3d& p_depth);

// Metres per count of the depth a session stores (depth.png, and depth on the wire): a quarter of a
// millimetre. The temporal filter's mean of N whole-millimetre Kinect frames carries fractions of a
// millimetre; whole millimetres would add 0.29 mm RMS of rounding to a mean that is good to about
// 0.8 mm at the rig's working distance (measured by DepthStorage in sim_render_test: +0.33 mm in
// quadrature for 1 mm, +0.02 mm for 0.25 mm). 16 bits of quarter millimetres reach 16.4 m, past
// the Kinect's range. The manifest records the unit as depth_unit_m.
inline constexpr double kSessionDepthUnitM = 0.25e-3;

// Temporal filter of §3.2.2: the per-pixel mean of the non-zero readings of N frames, and the count.
struct TemporalFilterResult {
  // Mean depth in metres per pixel (0 where no frame had a reading).
  std::vector<float> mean_m;
  std::vector<uint8_t> count;
  int width = 0, height = 0;
};
TemporalFilterResult TemporalFilter(std::span<const DepthImage> frames);
// Rounds a filtered mean into depth counts of unit_m.
DepthImage QuantizeDepth(const TemporalFilterResult& filtered, double unit_m);

}  // namespace hair
