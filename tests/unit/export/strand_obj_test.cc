#include "server/export/strand_obj.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

namespace hair {
namespace {

std::vector<Strand> TwoStrands() {
  Strand a, b, lone;
  a.points = {{0.f, 0.1f, 1.f}, {0.01f, 0.09f, 1.02f}, {0.02f, 0.05f, 1.03f}};
  b.points = {{-0.05f, 0.12f, 0.98f}, {-0.06f, 0.1f, 0.97f}};
  lone.points = {{1.f, 2.f, 3.f}};  // one point: not a polyline, left out
  return {a, lone, b};
}

TEST(StrandObj, TextHasOneVertexPerPointAndOneLinePerStrand) {
  const std::string text = StrandObjText(TwoStrands(), "hair-rig\nrig frame");
  EXPECT_EQ(text.rfind("# hair-rig\n# rig frame\n", 0), 0u);
  size_t v = 0, l = 0;
  for (size_t p = 0; (p = text.find("\nv ", p)) != std::string::npos; ++p) ++v;
  for (size_t p = 0; (p = text.find("\nl ", p)) != std::string::npos; ++p) ++l;
  EXPECT_EQ(v, 5u);
  EXPECT_EQ(l, 2u);
  EXPECT_NE(text.find("\nl 1 2 3\n"), std::string::npos);
  EXPECT_NE(text.find("\nl 4 5\n"), std::string::npos);
}

TEST(StrandObj, WriteThenReadGivesTheStrandsBack) {
  const auto dir = std::filesystem::temp_directory_path() / ("strand_obj_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "strands.obj";
  ASSERT_TRUE(WriteStrandObj(path, TwoStrands(), "test").ok());
  auto back = ReadStrandObj(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 2u);
  const std::vector<Strand> in = TwoStrands();
  for (size_t k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR((*back)[0].points[k][c], in[0].points[k][c], 1e-7);
  EXPECT_EQ((*back)[1].points.size(), 2u);
  EXPECT_NEAR((*back)[1].points[1][0], -0.06f, 1e-7);
  std::filesystem::remove_all(dir);
}

TEST(StrandObj, ParsesRelativeIndicesAndRejectsBadOnes) {
  auto rel = ParseStrandObj("v 0 0 0\nv 1 0 0\nv 2 0 0\nl -3 -2 -1\n", "t");
  ASSERT_TRUE(rel.ok()) << rel.status().ToString();
  ASSERT_EQ(rel->size(), 1u);
  EXPECT_EQ((*rel)[0].points[2][0], 2.f);
  auto out_of_range = ParseStrandObj("v 0 0 0\nv 1 0 0\nl 1 5\n", "t");
  ASSERT_FALSE(out_of_range.ok());
  EXPECT_NE(out_of_range.status().message().find("vertex 5 of 2"), std::string::npos);
  EXPECT_FALSE(ParseStrandObj("v 0 0\n", "t").ok());
  EXPECT_FALSE(ParseStrandObj("v 0 0 0\nl 1\n", "t").ok());
}

}  // namespace
}  // namespace hair
