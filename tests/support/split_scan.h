// Test support for registration on real scans: a Kinect v1 depth frame back-projected, a cloud
// split into two random halves with one moved, and the bunny's ground truth.
#pragma once

#include <cstdint>
#include <string>

#include "common/core/point_cloud.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"

namespace hair::testing {

// A 640x480 uint16 depth TIFF in millimetres back-projected with fx = fy = 525, cx = 320, cy = 240
// (tests/data/kinect_frames/intrinsics.xml); 0 is no point. Camera frame, metres.
Result<PointCloud> LoadKinectDepthFrame(const std::string& tiff_path);

struct SplitScan {
  PointCloud source, target;
  RigidTransform truth;  // target_from_source
};

// Every point of `cloud` goes to one of two halves at random (seeded); the source half is then
// moved by `rotation_deg` about a random axis through `cloud`'s centroid and by `translation_m`
// in a random direction. The target half stays.
SplitScan SplitAndMove(const PointCloud& cloud, double rotation_deg, double translation_m, uint64_t seed);

// The Stanford bunny's bun0 -> bun4 ground truth (tests/data/bunny; -34.4 deg about +Y).
RigidTransform BunnyTruth();

}  // namespace hair::testing
