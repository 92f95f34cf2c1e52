#include "common/sim/scene.h"

#include <cstdlib>
#include <optional>
#include <system_error>

#include "common/io/hair_format.h"
#include "common/io/obj_mesh.h"

namespace hair::sim {

namespace fs = std::filesystem;

Result<SceneKind> ParseSceneKind(const std::string& name) {
  if (name == "person") return SceneKind::kPerson;
  if (name == "wig") return SceneKind::kWig;
  return InvalidArgument("unknown scene '" + name +
                         "'; expected person (a head, shoulders and hair in the studio) or wig (a wig on a head form on a stand)");
}

const char* SceneKindName(SceneKind k) { return k == SceneKind::kWig ? "wig" : "person"; }

fs::path DefaultHeadMeshPath() {
  std::error_code ec;
  if (const char* env = std::getenv("HAIR_HEAD_MESH"); env && *env) return fs::path(env);
#ifdef HAIR_INSTALLED_HEAD_MESH
  if (fs::exists(HAIR_INSTALLED_HEAD_MESH, ec)) return fs::path(HAIR_INSTALLED_HEAD_MESH);
#endif
#ifdef HAIR_SOURCE_HEAD_MESH
  if (fs::exists(HAIR_SOURCE_HEAD_MESH, ec)) return fs::path(HAIR_SOURCE_HEAD_MESH);
#endif
  return {};
}

Status SceneOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(head.Validate());
  HAIR_RETURN_IF_ERROR(body.Validate());
  HAIR_RETURN_IF_ERROR(studio.Validate());
  if (hair.num_strands != 0) HAIR_RETURN_IF_ERROR(hair.Validate());
  if (!hair_file.empty()) HAIR_RETURN_IF_ERROR(place.Validate());
  if (hair_body_margin_m < 0 || hair_body_margin_m > 0.02) return InvalidArgument("scene: hair_body_margin_m must be 0..0.02 m");
  if ((head_form_albedo.array() < 0).any() || (head_form_albedo.array() > 1).any())
    return InvalidArgument("scene: head_form_albedo must be 0..1 per channel");
  if (eye_vertex_begin < 0 || eye_vertex_end < eye_vertex_begin) return InvalidArgument("scene: eye vertices must be 0 <= begin <= end");
  if ((eye_albedo.array() < 0).any() || (eye_albedo.array() > 1).any()) return InvalidArgument("scene: eye_albedo must be 0..1 per channel");
  if (stand_pole_radius_m < 0.005 || stand_pole_radius_m > 0.04) return InvalidArgument("scene: stand_pole_radius_m must be 0.005..0.04 m");
  if (stand_base_radius_m < 0.08 || stand_base_radius_m > 0.5) return InvalidArgument("scene: stand_base_radius_m must be 0.08..0.5 m");
  return Status::Ok();
}

bool IsSubjectMesh(const SceneMesh& m) { return m.name.rfind("subject/", 0) == 0; }

TriangleMesh SubjectBodySurface(const Scene& scene) {
  TriangleMesh all;
  for (const SceneMesh& m : scene.meshes)
    if (IsSubjectMesh(m)) AppendMesh(m.mesh, &all);
  return all;
}

TriangleMesh SubjectSurface(const Scene& scene) {
  TriangleMesh all;
  if (scene.head) AppendMesh(scene.head->mesh, &all);
  AppendMesh(SubjectBodySurface(scene), &all);
  return all;
}

Result<Scene> MakeEmptyStudio(const StudioOptions& o) {
  Scene s;
  HAIR_ASSIGN_OR_RETURN(s.meshes, MakeStudioMeshes(o));
  return s;
}

namespace {

Status AddHair(const SceneOptions& o, Scene* s) {
  if (!o.hair_file.empty()) {
    HAIR_ASSIGN_OR_RETURN(std::vector<Strand> strands, ReadStrandFile(o.hair_file.string()));
    HAIR_ASSIGN_OR_RETURN(s->hair, PlaceHair(*s->head, std::move(strands), o.place));
  } else if (o.hair.num_strands > 0) {
    HAIR_ASSIGN_OR_RETURN(s->hair, GrowHair(*s->head, o.hair));
  }
  return Status::Ok();
}

// The eyeballs of the head's OBJ file, placed as the head was.
Result<std::optional<SceneMesh>> LoadEyes(const SceneOptions& o, const HeadOptions& ho, const Head& head) {
  if (o.eye_vertex_end == o.eye_vertex_begin) return std::optional<SceneMesh>();
  HAIR_ASSIGN_OR_RETURN(TriangleMesh m, ReadObjMesh(ho.mesh_path));
  if (int(m.vertices.size()) < o.eye_vertex_end) return std::optional<SceneMesh>();  // not an ICT-FaceKit layout: no eyes
  SceneMesh eyes;
  eyes.name = "subject/eyes";
  eyes.material = Material::kSkin;
  eyes.albedo = o.eye_albedo;
  for (int i = o.eye_vertex_begin; i < o.eye_vertex_end; ++i)
    eyes.mesh.vertices.push_back((m.vertices[size_t(i)].cast<double>() * ho.mesh_scale - head.mesh_offset_m).cast<float>());
  for (const auto& t : m.triangles)
    if (t[0] >= o.eye_vertex_begin && t[0] < o.eye_vertex_end && t[1] >= o.eye_vertex_begin && t[1] < o.eye_vertex_end &&
        t[2] >= o.eye_vertex_begin && t[2] < o.eye_vertex_end)
      eyes.mesh.triangles.push_back({t[0] - o.eye_vertex_begin, t[1] - o.eye_vertex_begin, t[2] - o.eye_vertex_begin});
  if (eyes.mesh.triangles.empty()) return std::optional<SceneMesh>();
  eyes.vertex_normals = FaceNormals(eyes.mesh);
  return std::optional<SceneMesh>(std::move(eyes));
}

// Hair that falls onto the shoulders and back lies on them instead of passing through.
void DrapeOverBody(const Body& body, double margin_m, HairModel* hair) {
  for (Strand& st : hair->strands)
    for (auto& p : st.points) {
      Eigen::Vector3d q(p[0], p[1], p[2]);
      if (PushOutOfBody(body, margin_m, &q)) p = {float(q.x()), float(q.y()), float(q.z())};
    }
}

}  // namespace

Result<Scene> MakeScene(const SceneOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_ASSIGN_OR_RETURN(Scene s, MakeEmptyStudio(o.studio));
  HeadOptions ho = o.head;
  if (o.kind == SceneKind::kPerson) {
    if (o.head_mesh == "ellipsoid") {
      ho.mesh_path.clear();
      ho.neck_length_m = 0.15;  // into the body's neck
    } else {
      ho.mesh_path = o.head_mesh.empty() ? DefaultHeadMeshPath() : o.head_mesh;
      if (ho.mesh_path.empty())
        return NotFound(
            "scene: no default head mesh: set HAIR_HEAD_MESH to the ICT-FaceKit generic_neutral_mesh.obj, give one (--head), or use the "
            "ellipsoid head");
    }
    HAIR_ASSIGN_OR_RETURN(s.head, MakeHead(ho));
    if (!ho.mesh_path.empty()) {
      HAIR_ASSIGN_OR_RETURN(std::optional<SceneMesh> eyes, LoadEyes(o, ho, *s.head));
      if (eyes) s.meshes.push_back(std::move(*eyes));
    }
    BodyOptions bo = o.body;
    bo.skin_albedo = s.skin_albedo;
    HAIR_ASSIGN_OR_RETURN(Body body, MakeBody(bo));
    s.meshes.push_back(body.neck);
    s.meshes.push_back(body.torso);
    HAIR_RETURN_IF_ERROR(AddHair(o, &s));
    if (s.hair) DrapeOverBody(body, o.hair_body_margin_m, &*s.hair);
    return s;
  }
  // The wig: hair on a smooth head form, on a pole that stands on a round base on the floor.
  ho.mesh_path.clear();
  ho.neck_length_m = 0.12;
  HAIR_ASSIGN_OR_RETURN(s.head, MakeHead(ho));
  s.skin_albedo = o.head_form_albedo;
  const double neck_bottom = -0.65 * s.head->semi_axes_m.y() - ho.neck_length_m, floor_y = -o.studio.floor_below_m;
  SceneMesh pole;
  pole.name = "subject/stand-pole";
  pole.mesh = MakeCylinder({0, floor_y + 0.03, 0}, {0, neck_bottom + 0.02, 0}, o.stand_pole_radius_m, 16, false);
  pole.vertex_normals = FaceNormals(pole.mesh);
  pole.albedo = Eigen::Vector3d(0.05, 0.05, 0.05);
  SceneMesh base;
  base.name = "subject/stand-base";
  base.mesh = MakeCylinder({0, floor_y, 0}, {0, floor_y + 0.03, 0}, o.stand_base_radius_m, 48, true);
  base.vertex_normals = FaceNormals(base.mesh);
  base.albedo = Eigen::Vector3d(0.05, 0.05, 0.05);
  s.meshes.push_back(std::move(pole));
  s.meshes.push_back(std::move(base));
  HAIR_RETURN_IF_ERROR(AddHair(o, &s));
  return s;
}

}  // namespace hair::sim
