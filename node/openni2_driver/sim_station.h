// The scene and rig behind a simulated station URI, shared by the OpenNI2 plugin (depth, RGB) and
// the node's simulated DSLR, so that both see the same head of hair from the same pose.
#pragma once

#include "common/sim/rig.h"
#include "common/sim/simulator.h"
#include "node/openni2_driver/sim_uri.h"

namespace hair::node {

struct SimStationScene {
  SimStationUri uri;
  sim::SimRig rig;
  sim::Scene scene;
  const StationCalibration& station() const { return rig.truth.stations[size_t(uri.station_id - 1)]; }
};

Result<SimStationScene> MakeSimStationScene(const SimStationUri& uri);

}  // namespace hair::node
