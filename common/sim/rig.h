// The simulated rig: N stations on a circle around the head (thesis §3.1.1), with seeded perturbations.
#pragma once

#include <cstdint>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/types.h"
#include "common/io/rig_calibration.h"

namespace hair::sim {

struct RigOptions {
  // Number of stations, 1..8, evenly spaced around the head.
  int num_stations = 4;
  // Distance from the head centre to each depth camera, metres.
  double radius_m = 1.2;
  // Height of the cameras above the head centre, metres; they look at the centre.
  double height_m = 0.05;
  // Standard deviation of the perturbation of each station's rotation, degrees.
  double rotation_sigma_deg = 2.0;
  // Standard deviation of the perturbation of each station's position, metres.
  double translation_sigma_m = 0.02;
  // Relative spread of the true focal lengths around the factory value (0.01 = 1 %).
  double focal_spread = 0.01;
  // Seed of everything above; the same seed always gives the same rig.
  uint64_t seed = 20261213;
  Status Validate() const;
};

// Factory (nominal) intrinsics of a Kinect v1 depth camera, RGB camera and a 20 mm APS-C DSLR.
Intrinsics NominalIrIntrinsics();
Intrinsics NominalRgbIntrinsics();
Intrinsics NominalDslrIntrinsics();
// The §3.1.2 offset: depth pixel (u, v) sees IR pixel (u + 5, v + 4).
Eigen::Vector2d NominalIrToDepthOffsetPx();

// The true rig: every station's intrinsics and poses. Rig frame: origin at the head centre,
// +Y up, station 1 on +Z looking at the head. A station's frame is its depth camera's.
struct SimRig {
  RigCalibration truth;
  // Nominal values, as a real station's device.json would report them.
  std::vector<StationCalibration> factory;
};

Result<SimRig> MakeRig(const RigOptions& options);

// Camera-from-rig transforms of a station's three cameras.
RigidTransform DepthFromRig(const StationCalibration& s);
RigidTransform RgbFromRig(const StationCalibration& s);
RigidTransform DslrFromRig(const StationCalibration& s);

}  // namespace hair::sim
