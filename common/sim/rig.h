// The simulated rig: N stations on a circle around the head (thesis §3.1.1), with seeded perturbations.
#pragma once

#include <cstdint>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/types.h"
#include "common/io/rig_calibration.h"

namespace hair::sim {

struct RigOptions {
  // Number of stations, 1..8, nominally evenly spaced around the head.
  int num_stations = 4;
  // Nominal distance from the head centre to each depth camera, metres.
  double radius_m = 1.2;
  // Nominal height of the cameras above the head centre, metres; they look at the centre.
  double height_m = 0.05;
  // Per-station geometry of this rig, as real rigs differ from one set-up to the next: each
  // station's radius and height are the nominal ones plus a seeded draw uniform within +- these,
  // metres; the angular gap between neighbours is 360 / n degrees within +- angle_jitter_deg
  // (each station turns by up to half of it). 0 = the nominal circle. Station 1 stays on +Z (it
  // fixes the rig frame); every station still looks at the head centre.
  double radius_jitter_m = 0.10;
  double height_jitter_m = 0.08;
  double angle_jitter_deg = 8.0;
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
  // Nominal values, as a real station's device.json would report them; rig_from_station is the
  // station's set-up pose (this rig's geometry) before the perturbation.
  std::vector<StationCalibration> factory;
};

Result<SimRig> MakeRig(const RigOptions& options);

// Camera-from-rig transforms of a station's three cameras.
RigidTransform DepthFromRig(const StationCalibration& s);
RigidTransform RgbFromRig(const StationCalibration& s);
RigidTransform DslrFromRig(const StationCalibration& s);

}  // namespace hair::sim
