// What stands in front of the rig: a person (a head with a face, neck, shoulders, clothing and
// hair) or a wig on a head form on a stand, in the studio room; or the room with a board.
#pragma once

#include <filesystem>
#include <string>

#include "common/core/status.h"
#include "common/sim/body.h"
#include "common/sim/hair_growth.h"
#include "common/sim/head.h"
#include "common/sim/simulator.h"
#include "common/sim/studio.h"

namespace hair::sim {

enum class SceneKind { kPerson, kWig };
// "person" or "wig"; anything else is an error that names both.
Result<SceneKind> ParseSceneKind(const std::string& name);
const char* SceneKindName(SceneKind kind);

// The ICT-FaceKit head the person scene uses when no mesh is given: $HAIR_HEAD_MESH if set, else
// the installed copy (share/hair-rig/head), else the source tree's tests/data/head. Empty when
// none of them exists.
std::filesystem::path DefaultHeadMeshPath();

struct SceneOptions {
  SceneKind kind = SceneKind::kPerson;
  // Person: the head mesh (.obj, ICT-FaceKit layout; head.mesh_scale converts its units); empty
  // means DefaultHeadMeshPath(), and "ellipsoid" the built-in ellipsoid head. Unused by the wig,
  // whose head form is always the smooth ellipsoid.
  std::filesystem::path head_mesh;
  HeadOptions head;
  // The eyeballs of an ICT-FaceKit mesh, vertices [begin, end) of the same file (21451..24590),
  // drawn so the eye sockets are not holes; begin == end draws none. Their linear RGB albedo
  // stands for sclera and iris together (the renderer has one albedo per mesh), 0..1.
  int eye_vertex_begin = 21451;
  int eye_vertex_end = 24591;
  Eigen::Vector3d eye_albedo{0.42, 0.38, 0.35};
  BodyOptions body;
  StudioOptions studio;
  // Hair: grown with `hair` unless hair_file (.hair / .data) is given, then placed with `place`.
  // hair.num_strands 0 is no hair.
  HairOptions hair;
  std::filesystem::path hair_file;
  PlaceHairOptions place;
  // Hair points are kept this far outside the body, metres (0..0.02).
  double hair_body_margin_m = 0.003;
  // The wig scene: the head form's canvas, and its stand (a pole on a round base on the floor).
  Eigen::Vector3d head_form_albedo{0.62, 0.55, 0.45};
  double stand_pole_radius_m = 0.014;
  double stand_base_radius_m = 0.22;
  Status Validate() const;
};

Result<Scene> MakeScene(const SceneOptions& options);

// The studio room with no one in it (a calibration board goes in front of the rig).
Result<Scene> MakeEmptyStudio(const StudioOptions& options);

// The subject's surfaces other than the head and hair (the body, the wig's stand) are the scene
// meshes named "subject/...".
bool IsSubjectMesh(const SceneMesh& mesh);
// The subject's meshes as one mesh (truth/<session>/body.ply), and with the head: the true solid
// surface of what was captured, the hair aside.
TriangleMesh SubjectBodySurface(const Scene& scene);
TriangleMesh SubjectSurface(const Scene& scene);

}  // namespace hair::sim
