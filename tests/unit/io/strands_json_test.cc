#include "common/io/strands_json.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/support/test_data.h"

namespace hair {
namespace {

TEST(StrandsJson, RoundTripsStagesAndProvenance) {
  testing::ScopedTempDir tmp;
  StrandSet set;
  StrandRecord r;
  r.id = 7;
  r.view = 2;
  r.provenance = "auto";
  r.strand.points = {{0.1f, 0.2f, 0.3f}, {0.1f, 0.1f, 0.3f}};
  set.stages.push_back({"lifted", {r}});
  set.stages.push_back({"final", {r, r}});
  ASSERT_TRUE(WriteStrandsJson(tmp.path() / "s.json", set).ok());
  auto back = ReadStrandsJson(tmp.path() / "s.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->stages.size(), 2u);
  ASSERT_NE(back->Stage("final"), nullptr);
  EXPECT_EQ(back->Stage("final")->size(), 2u);
  EXPECT_EQ(back->Stage("lifted")->at(0).provenance, "auto");
  EXPECT_EQ(back->Stage("lifted")->at(0).strand.points[1][1], 0.1f);
  EXPECT_EQ(back->Stage("nope"), nullptr);
  std::ofstream(tmp.path() / "bad.json") << "{\"format\": \"hair-rig strands\", \"units\": \"mm\"}";
  EXPECT_FALSE(ReadStrandsJson(tmp.path() / "bad.json").ok());
}

}  // namespace
}  // namespace hair
