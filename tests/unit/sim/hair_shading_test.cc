// Hair fibre shading and self-shadowing (common/sim/hair_shading.h, shadow_map.h): the Marschner lobes
// where they must be, the opacity maps dark inside a head of hair, and renders that do not depend on
// which thread asked for the maps first.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <thread>

#include "common/sim/hair_shading.h"
#include "common/sim/rig.h"
#include "common/sim/shadow_map.h"
#include "common/sim/simulator.h"

namespace hair::sim {
namespace {

const Eigen::Vector3f kDarkBrown(0.10f, 0.06f, 0.035f);

TEST(HairShading, DefaultsAreValid) {
  EXPECT_TRUE(MarschnerOptions{}.Validate().ok());
  EXPECT_TRUE(ShadowMapOptions{}.Validate().ok());
  EXPECT_TRUE(RenderOptions{}.Validate().ok());
  MarschnerOptions bad;
  bad.r_width_deg = 0;
  EXPECT_FALSE(bad.Validate().ok());
  ShadowMapOptions bad_map;
  bad_map.strand_opacity = 2;
  EXPECT_FALSE(bad_map.Validate().ok());
}

TEST(HairShading, AbsorptionFollowsAlbedo) {
  Eigen::Vector3f dark = HairAbsorption(kDarkBrown, 0.3), light = HairAbsorption(Eigen::Vector3f(0.6f, 0.45f, 0.3f), 0.3);
  for (int c = 0; c < 3; ++c) EXPECT_GT(dark[c], light[c]);
  // Blue is absorbed most in brown hair.
  EXPECT_GT(dark[2], dark[0]);
}

// Longitudinal angle theta (to the normal plane, positive towards the tip) and azimuth phi about a fibre along +y.
Eigen::Vector3f Direction(double theta_deg, double phi_deg) {
  double t = theta_deg * M_PI / 180, p = phi_deg * M_PI / 180;
  return Eigen::Vector3f(float(std::cos(t) * std::sin(p)), float(std::sin(t)), float(std::cos(t) * std::cos(p)));
}

TEST(HairShading, LightFromBehindShowsTransmission) {
  MarschnerParams p{MarschnerOptions{}};
  FibreColor c = MakeFibreColor(kDarkBrown, 0.3);
  const Eigen::Vector3f t = Eigen::Vector3f::UnitY();
  const Eigen::Vector3f view = Direction(0, 0);
  // A light behind the fibre (phi = 180) at theta_i = 3 alpha - theta_r puts TT at its peak (theta_h = alpha).
  FibreLobes behind = ShadeFibre(p, t, Direction(6, 180), view, c);
  FibreLobes front = ShadeFibre(p, t, Direction(6, 0), view, c);
  EXPECT_GT(behind.tt.sum(), 0.05f);
  EXPECT_LT(front.tt.sum(), 1e-4f);
  EXPECT_GT(behind.Sum().sum(), 1.5f * behind.diffuse.sum());
  // TT carries the hair's colour: red passes, blue is absorbed.
  EXPECT_GT(behind.tt[0], behind.tt[2]);
}

TEST(HairShading, PrimaryHighlightIsWhiteAndSecondaryIsColoured) {
  MarschnerParams p{MarschnerOptions{}};
  FibreColor c = MakeFibreColor(kDarkBrown, 0.3);
  const Eigen::Vector3f t = Eigen::Vector3f::UnitY();
  FibreLobes at_r = ShadeFibre(p, t, Direction(-12, 0), Direction(0, 0), c);   // theta_h = -6 deg = -2 alpha
  FibreLobes at_trt = ShadeFibre(p, t, Direction(18, 0), Direction(0, 0), c);  // theta_h = +9 deg = 3 alpha
  ASSERT_GT(at_r.r.sum(), 0);
  ASSERT_GT(at_trt.trt.sum(), 0);
  auto chroma = [](const Eigen::Vector3f& v) { return (v.maxCoeff() - v.minCoeff()) / v.maxCoeff(); };
  EXPECT_LT(chroma(at_r.r), 1e-5f);
  EXPECT_GT(chroma(at_trt.trt), 0.3f);
  EXPECT_GT(at_trt.trt[0], at_trt.trt[2]);
  // R peaks towards the root, TRT towards the tip.
  EXPECT_GT(at_r.r.sum(), ShadeFibre(p, t, Direction(18, 0), Direction(0, 0), c).r.sum());
  EXPECT_GT(at_trt.trt.sum(), ShadeFibre(p, t, Direction(-12, 0), Direction(0, 0), c).trt.sum());
}

class HeadOfHair : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto head = MakeHead({});
    ASSERT_TRUE(head.ok());
    head_ = new Head(*head);
    HairOptions ho;
    ho.num_strands = 30000;
    auto hair = GrowHair(*head, ho);
    ASSERT_TRUE(hair.ok());
    hair_ = new HairModel(std::move(hair).value());
  }
  static void TearDownTestSuite() {
    delete head_;
    delete hair_;
  }
  // Every third strand: enough hair for the renders, a third of their time.
  static HairModel Thinned() {
    HairModel m = *hair_;
    m.strands.clear();
    for (size_t i = 0; i < hair_->strands.size(); i += 3) m.strands.push_back(hair_->strands[i]);
    return m;
  }
  static Head* head_;
  static HairModel* hair_;
};
Head* HeadOfHair::head_ = nullptr;
HairModel* HeadOfHair::hair_ = nullptr;

TEST_F(HeadOfHair, InsideTheHairIsDarkerThanItsSurface) {
  Lighting top;
  top.lights = {{Eigen::Vector3d(0, 1, 0), 1.0}};
  auto maps = BuildShadowMaps(ShadowMapOptions{}, top, hair_->strands, hair_->wisp_radius_m, {&head_->mesh});
  ASSERT_TRUE(maps.ok()) << maps.status().ToString();
  ASSERT_EQ(maps->lights.size(), 1u);
  const ShadowMap& m = maps->lights[0];
  // Down through the crown from above the hair: the top of the hair is lit, inside it goes dark.
  float top_y = -1;
  for (const Strand& s : hair_->strands)
    for (const auto& p : s.points)
      if (std::abs(p[0]) < 0.01f && std::abs(p[2]) < 0.01f) top_y = std::max(top_y, p[1]);
  ASSERT_GT(top_y, 0.05f);
  float surface = m.Transmittance(Eigen::Vector3f(0, top_y, 0));
  float one_cm = m.Transmittance(Eigen::Vector3f(0, top_y - 0.01f, 0));
  float two_cm = m.Transmittance(Eigen::Vector3f(0, top_y - 0.02f, 0));
  EXPECT_GT(surface, 0.6f);
  EXPECT_LT(two_cm, 0.25f);
  EXPECT_LT(two_cm, one_cm);
  EXPECT_LT(one_cm, surface);
  // The head is opaque: below the crown's skin nothing of this light arrives.
  EXPECT_LT(m.Transmittance(Eigen::Vector3f(0, 0, 0)), 1e-3f);
  EXPECT_FLOAT_EQ(m.Transmittance(Eigen::Vector3f(0, 0.5f, 0)), 1.f);
  std::printf("[ figures  ] top light through the crown: transmittance %.2f at the surface, %.2f at 1 cm, %.3f at 2 cm\n", surface, one_cm, two_cm);
}

TEST_F(HeadOfHair, ShadowMapsAreDeterministicAndSharedAcrossThreads) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  Scene scene = MakeStudio();
  scene.head = *head_;
  scene.hair = Thinned();
  StationCalibration st = rig->truth.stations[0];
  // Small DSLR views keep the test quick; the maps do not depend on the camera.
  st.dslr.width /= 8;
  st.dslr.height /= 8;
  st.dslr.fx /= 8;
  st.dslr.fy /= 8;
  st.dslr.cx /= 8;
  st.dslr.cy /= 8;
  Frame views[2];
  std::thread a([&] { views[0] = RenderDslrView(scene, st); });
  std::thread b([&] { views[1] = RenderDslrView(scene, st); });
  a.join();
  b.join();
  EXPECT_EQ(scene.shadow_cache->builds(), 1);
  Scene fresh = scene;
  fresh.shadow_cache = std::make_shared<ShadowMapCache>();
  Frame again = RenderDslrView(fresh, st);
  ASSERT_EQ(views[0].color.size(), again.color.size());
  size_t hair = 0;
  for (size_t i = 0; i < again.color.size(); ++i) {
    ASSERT_EQ(views[0].color[i], views[1].color[i]) << "pixel " << i;
    ASSERT_EQ(views[0].color[i], again.color[i]) << "pixel " << i;
    hair += again.hair_alpha[i] > 0.5f;
  }
  EXPECT_GT(hair, 1000u);
  // Without the shadows the same view is brighter in the hair.
  double lit = 0, shadowed = 0;
  for (size_t i = 0; i < again.color.size(); ++i)
    if (again.hair_alpha[i] > 0.5f) shadowed += again.color[i].sum();
  Scene unshadowed = scene;
  unshadowed.shadow_maps.strand_opacity = 0;
  unshadowed.shadow_maps.occluder_bias_m = 0.1;
  Frame open = RenderDslrView(unshadowed, st);
  for (size_t i = 0; i < open.color.size(); ++i)
    if (again.hair_alpha[i] > 0.5f) lit += open.color[i].sum();
  EXPECT_GT(lit, 1.2 * shadowed);
}

TEST_F(HeadOfHair, RimLightBrightensTheHair) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  StationCalibration st = rig->truth.stations[0];
  st.dslr.width /= 8;
  st.dslr.height /= 8;
  st.dslr.fx /= 8;
  st.dslr.fy /= 8;
  st.dslr.cx /= 8;
  st.dslr.cy /= 8;
  Scene with_rim = MakeStudio();
  with_rim.head = *head_;
  with_rim.hair = Thinned();
  Scene no_rim = with_rim;
  no_rim.shadow_cache = std::make_shared<ShadowMapCache>();
  ASSERT_EQ(no_rim.lighting.lights.size(), 3u);
  no_rim.lighting.lights[2].intensity = 0;
  Frame a = RenderDslrView(with_rim, st), b = RenderDslrView(no_rim, st);
  double sa = 0, sb = 0;
  for (size_t i = 0; i < a.color.size(); ++i)
    if (a.hair_alpha[i] > 0.5f) {
      sa += a.color[i].sum();
      sb += b.color[i].sum();
    }
  EXPECT_GT(sa, 1.02 * sb);
}

}  // namespace
}  // namespace hair::sim
