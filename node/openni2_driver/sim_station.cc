#include "node/openni2_driver/sim_station.h"

namespace hair::node {

Result<SimStationScene> MakeSimStationScene(const SimStationUri& u) {
  SimStationScene s;
  s.uri = u;
  sim::RigOptions ro;
  ro.num_stations = u.num_stations;
  ro.seed = u.rig_seed;
  HAIR_ASSIGN_OR_RETURN(s.rig, sim::MakeRig(ro));
  sim::HeadOptions ho;
  if (!u.head.empty()) ho.mesh_path = u.head;
  HAIR_ASSIGN_OR_RETURN(sim::Head head, sim::MakeHead(ho));
  s.scene = sim::MakeStudio();
  s.scene.head = head;
  if (u.strands > 0) {
    sim::HairOptions hopt;
    HAIR_ASSIGN_OR_RETURN(hopt.style, sim::ParseHairStyle(u.style));
    hopt.num_strands = u.strands;
    hopt.seed = u.seed;
    HAIR_ASSIGN_OR_RETURN(s.scene.hair, sim::GrowHair(head, hopt));
  }
  return s;
}

}  // namespace hair::node
