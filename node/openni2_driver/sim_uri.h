// URIs of simulated stations for the OpenNI2 driver plugin: "hairsim://station/N?key=value&...".
#pragma once

#include <cstdint>
#include <string>

#include "common/core/status.h"

namespace hair::node {

struct SimStationUri {
  int station_id = 1;
  int num_stations = 4;
  uint64_t rig_seed = 20261213;
  uint64_t seed = 1;
  int strands = 2000;
  std::string style = "straight";
  std::string scene = "person";  // person or wig (common/sim/scene.h)
  std::string head;              // OBJ path or "ellipsoid"; empty for the default ICT-FaceKit head
  std::string world;             // world file (sim_station.h); empty for a world that never changes
  double fps = 30;
  std::string ToString() const;
};

inline constexpr const char* kSimUriScheme = "hairsim://";

// Parses "hairsim://station/N[?rig_seed=R&seed=S&strands=K&style=wavy&stations=4&fps=30&scene=person|wig&head=PATH&world=PATH]".
Result<SimStationUri> ParseSimStationUri(const std::string& uri);

}  // namespace hair::node
