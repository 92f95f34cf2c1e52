// The person and the wig in the studio room (common/sim/scene.h, body.h, studio.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "common/sim/body.h"
#include "common/sim/rig.h"
#include "common/sim/scene.h"
#include "common/sim/studio.h"

namespace hair::sim {
namespace {

const SceneMesh* Find(const Scene& s, const std::string& name) {
  for (const SceneMesh& m : s.meshes)
    if (m.name == name) return &m;
  return nullptr;
}

void Bounds(const TriangleMesh& m, Eigen::Vector3f* lo, Eigen::Vector3f* hi) {
  *lo = Eigen::Vector3f::Constant(1e9);
  *hi = Eigen::Vector3f::Constant(-1e9);
  for (const auto& v : m.vertices) {
    *lo = lo->cwiseMin(v);
    *hi = hi->cwiseMax(v);
  }
}

SceneOptions SmallPerson() {
  SceneOptions o;
  o.hair.num_strands = 300;
  return o;
}

TEST(SceneOptions, DefaultsAreValid) {
  EXPECT_TRUE(SceneOptions{}.Validate().ok());
  EXPECT_TRUE(StudioOptions{}.Validate().ok());
  EXPECT_TRUE(BodyOptions{}.Validate().ok());
}

TEST(SceneOptions, BadValuesAreErrorsThatSayWhatWasExpected) {
  auto k = ParseSceneKind("mannequin");
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.status().message().find("person"), std::string::npos);
  EXPECT_NE(k.status().message().find("wig"), std::string::npos);
  EXPECT_EQ(*ParseSceneKind("wig"), SceneKind::kWig);
  EXPECT_STREQ(SceneKindName(*ParseSceneKind("person")), "person");
  StudioOptions st;
  st.backdrop_distance_m = 5;  // behind the back wall
  EXPECT_FALSE(st.Validate().ok());
  BodyOptions b;
  b.shoulder_width_m = 0.9;
  EXPECT_NE(b.Validate().message().find("shoulder_width_m"), std::string::npos);
  SceneOptions o;
  o.head_mesh = "/no/such/head.obj";
  EXPECT_FALSE(MakeScene(o).ok());
}

TEST(DefaultHeadMesh, IsTheIctHeadAndTheEnvironmentOverridesIt) {
  std::filesystem::path p = DefaultHeadMeshPath();
  ASSERT_FALSE(p.empty());
  EXPECT_TRUE(std::filesystem::exists(p)) << p;
  EXPECT_EQ(p.filename(), "generic_neutral_mesh.obj");
  ::setenv("HAIR_HEAD_MESH", "/elsewhere/head.obj", 1);
  EXPECT_EQ(DefaultHeadMeshPath(), "/elsewhere/head.obj");
  ::unsetenv("HAIR_HEAD_MESH");
}

TEST(PersonScene, HasAFaceABodyAndARoom) {
  auto s = MakeScene(SmallPerson());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_TRUE(s->head);
  EXPECT_EQ(s->head->mesh.vertices.size(), 11248u);  // the ICT head's skin
  ASSERT_TRUE(s->hair);
  EXPECT_EQ(s->hair->strands.size(), 300u);
  for (const char* name :
       {"subject/neck", "subject/torso", "subject/eyes", "studio/floor", "studio/walls", "studio/ceiling", "studio/backdrop", "studio/stand-key",
        "studio/stand-fill", "studio/stand-rim", "studio/softbox-key", "studio/stool", "studio/table", "studio/cabinet", "studio/plant"})
    EXPECT_NE(Find(*s, name), nullptr) << name;
  EXPECT_EQ(Find(*s, "subject/neck")->material, Material::kSkin);
  EXPECT_EQ(Find(*s, "subject/torso")->material, Material::kClothing);
  EXPECT_EQ(Find(*s, "studio/floor")->material, Material::kBackdrop);
  // The face looks at station 1 (+z): the nose is the frontmost point, below the cranium centre.
  auto nose = *std::max_element(s->head->mesh.vertices.begin(), s->head->mesh.vertices.end(),
                                [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a.z() < b.z(); });
  EXPECT_GT(nose.z(), 0.10);
  EXPECT_LT(nose.y(), 0.0);
  EXPECT_NEAR(nose.x(), 0.0, 0.005);
}

TEST(PersonScene, ShouldersAreWideLeftRightAndThinFrontBack) {
  auto s = MakeScene(SmallPerson());
  ASSERT_TRUE(s.ok());
  Eigen::Vector3f lo, hi;
  Bounds(Find(*s, "subject/torso")->mesh, &lo, &hi);
  EXPECT_NEAR(hi.x() - lo.x(), 0.41, 0.01);
  EXPECT_NEAR(hi.z() - lo.z(), 0.225, 0.01);
  EXPECT_GT((hi.x() - lo.x()) / (hi.z() - lo.z()), 1.6);
  // The body reaches below the Kinects' view (0.41 m below the centre at 1.1 m) and joins the head.
  EXPECT_LT(lo.y(), -0.6);
  Eigen::Vector3f nlo, nhi;
  Bounds(Find(*s, "subject/neck")->mesh, &nlo, &nhi);
  EXPECT_GT(nhi.y(), -0.12);  // inside the head's neck
}

TEST(PersonScene, FloorIsBelowTheHeadAndEveryStudioSurfaceIsAwayFromThePerson) {
  auto s = MakeScene(SmallPerson());
  ASSERT_TRUE(s.ok());
  Eigen::Vector3f lo, hi;
  Bounds(Find(*s, "studio/floor")->mesh, &lo, &hi);
  EXPECT_NEAR(hi.y(), -1.6, 1e-4);
  EXPECT_GT(hi.x() - lo.x(), 6.0);  // a room, wider than the rig
  for (const SceneMesh& m : s->meshes) {
    if (IsSubjectMesh(m)) continue;
    for (const auto& v : m.mesh.vertices) ASSERT_GT(v.norm(), 1.4) << m.name << " stands too close to the person";
  }
}

TEST(PersonScene, HairGrowsOnTheScalpAndLiesOnTheShoulders) {
  SceneOptions o = SmallPerson();
  o.hair.num_strands = 1500;
  o.hair.length_m = 0.30;
  auto s = MakeScene(o);
  ASSERT_TRUE(s.ok());
  BodyOptions bo;
  auto body = MakeBody(bo);
  ASSERT_TRUE(body.ok());
  size_t inside = 0, points = 0;
  for (const Strand& st : s->hair->strands) {
    const auto& r = st.points[0];
    // No root on the face: in front of the ears, roots are above the forehead's hairline.
    if (r[2] > 0.05) EXPECT_GT(r[1], 0.05) << "a root on the face at y " << r[1] << " z " << r[2];
    EXPECT_GT(r[1], -0.07);  // nothing grows below the nape
    for (const auto& p : st.points) {
      Eigen::Vector3d q(p[0], p[1], p[2]);
      inside += PushOutOfBody(*body, 0.0, &q) ? 1 : 0;
      ++points;
    }
  }
  EXPECT_EQ(inside, 0u) << "of " << points << " hair points";
}

TEST(PersonScene, CollisionEllipsoidFitsTheIctCranium) {
  auto s = MakeScene(SmallPerson());
  ASSERT_TRUE(s.ok());
  std::vector<double> r;
  for (const auto& v : s->head->mesh.vertices)
    if (v.y() > 0.015) r.push_back((v.cast<double>() - s->head->centre_m).cwiseQuotient(s->head->semi_axes_m).norm());
  std::sort(r.begin(), r.end());
  EXPECT_NEAR(r[r.size() / 2], 1.0, 0.03);
  EXPECT_LT(r[r.size() * 9 / 10], 1.05);
}

// What each station's depth camera sees, noise-free.
std::vector<Frame> DepthViews(const Scene& scene, const SimRig& rig) {
  std::vector<Frame> f;
  for (const auto& st : rig.truth.stations) f.push_back(RenderStationViews(scene, st).ir);
  return f;
}

TEST(PersonScene, IsNotRotationallySymmetricAndNothingHidesThePerson) {
  SceneOptions o = SmallPerson();
  o.hair.num_strands = 0;
  auto s = MakeScene(o);
  ASSERT_TRUE(s.ok());
  auto rig = MakeRig(RigOptions{});
  ASSERT_TRUE(rig.ok());
  const std::vector<Frame> full = DepthViews(*s, *rig);
  Scene alone = *s;
  alone.meshes.erase(std::remove_if(alone.meshes.begin(), alone.meshes.end(), [](const SceneMesh& m) { return !IsSubjectMesh(m); }),
                     alone.meshes.end());
  const std::vector<Frame> person = DepthViews(alone, *rig);
  std::vector<int> widest(full.size(), 0);
  for (size_t i = 0; i < full.size(); ++i) {
    size_t person_px = 0, hidden = 0, studio_px = 0;
    for (size_t p = 0; p < full[i].material.size(); ++p) {
      if (person[i].material[p] != Material::kNone) {
        ++person_px;
        hidden += full[i].material[p] == Material::kBackdrop ? 1 : 0;
      }
      studio_px += full[i].material[p] == Material::kBackdrop ? 1 : 0;
    }
    EXPECT_GT(person_px, 20000u) << "station " << i + 1;
    EXPECT_EQ(hidden, 0u) << "station " << i + 1 << ": a studio surface stands between it and the person";
    EXPECT_GT(studio_px, full[i].material.size() / 2) << "station " << i + 1 << " sees the room around the person";
    // The clothing's widest row: the shoulders.
    for (int v = 0; v < full[i].height; ++v) {
      int n = 0;
      for (int u = 0; u < full[i].width; ++u) n += full[i].material[full[i].Index(u, v)] == Material::kClothing ? 1 : 0;
      widest[i] = std::max(widest[i], n);
    }
  }
  // Front and back see the shoulders' 0.41 m, the sides their 0.23 m depth.
  EXPECT_GT(widest[0], 1.5 * widest[1]);
  EXPECT_GT(widest[2], 1.5 * widest[3]);
  // And the front and back differ beyond the head: the face against the back of the head.
  size_t differ = 0;
  for (size_t p = 0; p < full[0].z_m.size(); ++p) {
    int u = int(p % size_t(full[0].width));
    size_t q = p - size_t(u) + size_t(full[0].width - 1 - u);  // mirrored, as the back view of a symmetric scene would be
    if (person[0].material[p] == Material::kNone || person[2].material[q] == Material::kNone) continue;
    differ += std::abs(full[0].z_m[p] - full[2].z_m[q]) > 0.03 ? 1 : 0;
  }
  EXPECT_GT(differ, 2000u);
}

TEST(WigScene, IsAHeadFormOnAStandWithNoBody) {
  SceneOptions o;
  o.kind = SceneKind::kWig;
  o.hair.num_strands = 300;
  auto s = MakeScene(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_TRUE(s->head);
  ASSERT_TRUE(s->hair);
  EXPECT_EQ(Find(*s, "subject/torso"), nullptr);
  EXPECT_EQ(Find(*s, "subject/neck"), nullptr);
  const SceneMesh* pole = Find(*s, "subject/stand-pole");
  ASSERT_NE(pole, nullptr);
  ASSERT_NE(Find(*s, "subject/stand-base"), nullptr);
  Eigen::Vector3f lo, hi;
  Bounds(pole->mesh, &lo, &hi);
  EXPECT_NEAR(lo.y(), -1.6 + 0.03, 1e-3);  // on its base on the floor
  EXPECT_GT(hi.y(), -0.25);                // up into the head form's neck
  EXPECT_NE(Find(*s, "studio/floor"), nullptr);
  // The head form is the smooth ellipsoid, not the face.
  EXPECT_NEAR(s->head->semi_axes_m.x(), HeadOptions{}.semi_axes_m.x(), 1e-9);
  EXPECT_FALSE(SubjectBodySurface(*s).triangles.empty());
  // Station 1 sees the pole below the head form, though its foot is out of view.
  auto rig = MakeRig(RigOptions{});
  ASSERT_TRUE(rig.ok());
  Scene alone = *s;
  alone.meshes.erase(std::remove_if(alone.meshes.begin(), alone.meshes.end(), [](const SceneMesh& m) { return m.name != "subject/stand-pole"; }),
                     alone.meshes.end());
  alone.hair.reset();
  alone.head.reset();
  Frame f = RenderStationViews(alone, rig->truth.stations[0]).ir;
  EXPECT_GT(std::count(f.material.begin(), f.material.end(), Material::kBackdrop), 1000);
}

TEST(EmptyStudio, HasTheRoomAndNoOne) {
  auto s = MakeEmptyStudio(StudioOptions{});
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->head);
  EXPECT_FALSE(s->hair);
  EXPECT_GT(s->meshes.size(), 8u);
  for (const SceneMesh& m : s->meshes) EXPECT_FALSE(IsSubjectMesh(m)) << m.name;
  EXPECT_EQ(MakeStudio().meshes.size(), s->meshes.size());
}

TEST(Body, PushOutMovesInsidePointsToTheSurface) {
  auto b = MakeBody(BodyOptions{});
  ASSERT_TRUE(b.ok());
  Eigen::Vector3d p(0.05, -0.30, 0.0);
  EXPECT_TRUE(PushOutOfBody(*b, 0.0, &p));
  EXPECT_NEAR(std::abs(p.x()), 0.2, 0.02);  // out through the side, at the shoulders
  Eigen::Vector3d q(0.5, -0.30, 0.0);
  EXPECT_FALSE(PushOutOfBody(*b, 0.0, &q));
  Eigen::Vector3d above(0.0, 0.0, 0.0);
  EXPECT_FALSE(PushOutOfBody(*b, 0.0, &above));
}

}  // namespace
}  // namespace hair::sim
