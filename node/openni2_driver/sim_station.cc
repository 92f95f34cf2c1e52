#include "node/openni2_driver/sim_station.h"

#include "common/sim/scene.h"

namespace hair::node {

Result<SimStationScene> MakeSimStationScene(const SimStationUri& u) {
  SimStationScene s;
  s.uri = u;
  sim::RigOptions ro;
  ro.num_stations = u.num_stations;
  ro.seed = u.rig_seed;
  HAIR_ASSIGN_OR_RETURN(s.rig, sim::MakeRig(ro));
  sim::SceneOptions so;
  HAIR_ASSIGN_OR_RETURN(so.kind, sim::ParseSceneKind(u.scene));
  so.head_mesh = u.head;
  so.hair.num_strands = u.strands;
  if (u.strands > 0) {
    HAIR_ASSIGN_OR_RETURN(so.hair.style, sim::ParseHairStyle(u.style));
    so.hair.seed = u.seed;
  }
  HAIR_ASSIGN_OR_RETURN(s.scene, sim::MakeScene(so));
  return s;
}

}  // namespace hair::node
