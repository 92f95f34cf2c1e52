// Issue 12's realism targets, asserted: the simulator's DSLR photos of a full head of hair (30,000
// strands) in both scenes, measured on the true hair mask by the same code as `hair-eval realism`.
// Two stations per scene and style, the side (2) and the back (3), each held to the targets.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "common/codec/image_codec.h"
#include "common/sim/rig.h"
#include "common/sim/scene.h"
#include "common/sim/simulator.h"
#include "server/eval/realism.h"

namespace hair {
namespace {

using Case = std::tuple<sim::SceneKind, sim::HairStyle>;

class SimRealism : public ::testing::TestWithParam<Case> {};

TEST_P(SimRealism, DslrHairMeetsTheRealPhotoTargets) {
  const auto [kind, style] = GetParam();
  auto rig = sim::MakeRig({});
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  sim::SceneOptions so;
  so.kind = kind;
  so.hair.style = style;
  so.hair.num_strands = 30000;
  so.hair.seed = 5;
  auto scene = sim::MakeScene(so);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const std::string name = std::string(kind == sim::SceneKind::kPerson ? "person" : "wig") + " " + sim::HairStyleName(style);
  for (int station : {2, 3}) {
    SCOPED_TRACE(name + ", station " + std::to_string(station));
    sim::StationRenderOptions ro;
    ro.seed = 5;
    std::vector<uint8_t> mask;
    auto jpeg = sim::RenderDslrJpeg(*scene, rig->truth.stations[size_t(station - 1)], ro, &mask);
    ASSERT_TRUE(jpeg.ok()) << jpeg.status().ToString();
    auto photo = DecodeColor(*jpeg);
    ASSERT_TRUE(photo.ok()) << photo.status().ToString();
    auto stats = eval::MeasureHairRealism({}, *photo, mask);
    ASSERT_TRUE(stats.ok()) << stats.status().ToString();
    auto checks = eval::CheckRealismTargets({}, sim::HairStyleName(style), *stats);
    ASSERT_TRUE(checks.ok()) << checks.status().ToString();
    ASSERT_EQ(checks->size(), 4u);
    for (const auto& c : *checks) EXPECT_TRUE(c.pass) << c.statistic << " " << c.value << " misses " << c.requirement;
    std::printf("%-15s station %d: coherence %.3f share %.3f spread %.2f fine %.3f\n", name.c_str(), station, stats->median_coherence,
                stats->coherent_share, stats->luminance_spread, stats->fine_contrast);
  }
}

INSTANTIATE_TEST_SUITE_P(BothScenesEveryStyle, SimRealism,
                         ::testing::Combine(::testing::Values(sim::SceneKind::kPerson, sim::SceneKind::kWig),
                                            ::testing::Values(sim::HairStyle::kStraight, sim::HairStyle::kWavy, sim::HairStyle::kCurly)));

}  // namespace
}  // namespace hair
