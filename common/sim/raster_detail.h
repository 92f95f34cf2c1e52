// What raster.cc and strand_raster.cc share; not part of the simulator's interface.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/sim/raster.h"

namespace hair::sim {

// The shadow maps to use with these options, or null when they do not match the lights.
const ShadowMaps* UsableShadows(const RenderOptions& options);
// The lights' directions (toward the light) in the camera frame.
std::vector<Eigen::Vector3d> LightsInCamera(const RenderCamera& cam, const Lighting& lighting);

}  // namespace hair::sim
