// The scene and rig behind a simulated station URI, shared by the OpenNI2 plugin (depth, RGB, IR)
// and the node's simulated DSLR, so that both see the same head of hair from the same pose.
//
// A URI with world=PATH follows a changing simulated world (common/sim/sim_world.h).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/sim/rig.h"
#include "common/sim/sim_world.h"
#include "common/sim/simulator.h"
#include "node/openni2_driver/sim_uri.h"

namespace hair::node {

struct SimStationScene {
  SimStationUri uri;
  sim::SimRig rig;
  sim::Scene scene;  // the person or the wig in the studio (uri.scene)
  const StationCalibration& station() const { return rig.truth.stations[size_t(uri.station_id - 1)]; }
};

Result<SimStationScene> MakeSimStationScene(const SimStationUri& uri);

using sim::ReadSimWorld;
using sim::SimWorld;
using sim::WriteSimWorld;

// The scenes of a station's changing world.
class SimWorldScenes : public sim::SimWorldScenes {
 public:
  explicit SimWorldScenes(const SimStationScene& base) : sim::SimWorldScenes(base.rig, base.scene) {}
};

// Custom OpenNI2 device property of the plugin: the world generation its frames show (int).
inline constexpr int kSimWorldGenerationProperty = 0x48534701;

}  // namespace hair::node
