// The photo studio around the rig: a room with a floor, walls and a ceiling, a paper sweep behind
// the person, a light stand with a softbox at each studio light, and a few props off the axis.
// Rig frame: origin at the head centre, +Y up, the face and station 1 on +Z (rig.h).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/core/status.h"
#include "common/sim/simulator.h"

namespace hair::sim {

// Where the studio's three lights stand, as unit directions from the head centre (rig frame):
// the key from front-left above, the fill from front-right, the rim from behind above.
struct StudioLight {
  const char* name;
  Eigen::Vector3d direction_to_light;
};
std::vector<StudioLight> StudioLightDirections();

struct StudioOptions {
  // Floor below the head centre, metres, 0.8..2.2 (1.6: a standing person; the Kinects see it past ~4 m).
  double floor_below_m = 1.6;
  // Ceiling above the floor, metres, 2.4..5.
  double ceiling_height_m = 3.4;
  // Room: side walls at -+room_half_width_m on x, the front wall at +room_front_m on z, the back
  // wall at -room_back_m; metres, each 2.5..10 (the rig is 1.2 m in radius).
  double room_half_width_m = 3.6;
  double room_front_m = 3.8;
  double room_back_m = 3.4;
  // The paper sweep behind the person (-z): its upright part this far behind the head centre,
  // this wide and high, curving into the floor with this radius; metres.
  double backdrop_distance_m = 2.6;
  double backdrop_width_m = 2.72;
  double backdrop_height_m = 2.7;
  double backdrop_sweep_m = 0.6;
  // How far the paper runs forward on the floor from the foot of the curve, metres (0..3).
  double backdrop_floor_m = 1.0;
  // Light stands: the softbox's centre this far from the head centre along each light's direction, metres, 1..4.
  double light_distance_m = 2.0;
  // Softbox front, square side, metres, 0.2..1.5.
  double softbox_m = 0.6;
  bool light_stands = true;
  // A stool, a table, a cabinet and a potted plant, off the axis, between the stations' lines of sight.
  bool props = true;
  // Linear RGB albedos, each 0..1: the paper, the walls and ceiling, the floor (dark wood), the stands (black metal).
  Eigen::Vector3d backdrop_albedo{0.42, 0.42, 0.41};
  Eigen::Vector3d wall_albedo{0.55, 0.52, 0.47};
  Eigen::Vector3d floor_albedo{0.16, 0.11, 0.07};
  Eigen::Vector3d stand_albedo{0.03, 0.03, 0.03};
  // Wall, floor and ceiling tiles, metres, 0.05..1 (the renderer drops a triangle with a vertex out of view).
  double tile_m = 0.25;
  Status Validate() const;
};

// Every studio surface, as SceneMesh with Material::kBackdrop, in the rig frame.
Result<std::vector<SceneMesh>> MakeStudioMeshes(const StudioOptions& options);

// Mesh pieces shared with the scenes (a stand for the wig's head form).
TriangleMesh MakeCylinder(const Eigen::Vector3d& bottom, const Eigen::Vector3d& top, double radius_m, int segments, bool caps);
void AppendMesh(const TriangleMesh& part, TriangleMesh* mesh);

}  // namespace hair::sim
