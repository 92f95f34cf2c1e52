#include "common/io/hair_format.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

std::vector<Strand> TwoStrands() {
  Strand a, b;
  a.points = {{0, 0, 0}, {0, -1, 0}, {0, -2, 0.5f}};
  b.points = {{1, 0, 0}, {1, -1, 0}};
  return {a, b};
}

TEST(HairFormat, WriteThenReadKeepsStrandsAndBytes) {
  HairFile h = HairFile::FromStrands(TwoStrands(), "test");
  std::vector<uint8_t> bytes = SerializeHair(h);
  EXPECT_EQ(bytes.size(), 128u + 2 * 2 + 12 * 5);
  auto back = ParseHair(bytes, "mem");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->num_strands, 2u);
  EXPECT_EQ(back->num_points(), 5u);
  std::vector<Strand> s = back->ToStrands();
  EXPECT_EQ(s[0].points[2][2], 0.5f);
  EXPECT_EQ(SerializeHair(*back), bytes);
}

TEST(HairFormat, OptionalArraysRoundTrip) {
  HairFile h = HairFile::FromStrands(TwoStrands(), "with arrays");
  h.arrays |= 4 | 16;
  h.thickness.assign(5, 0.07f);
  h.colors.assign(15, 0.3f);
  auto bytes = SerializeHair(h);
  auto back = ParseHair(bytes, "mem");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->thickness.size(), 5u);
  EXPECT_EQ(back->colors.size(), 15u);
  EXPECT_EQ(SerializeHair(*back), bytes);
}

TEST(HairFormat, TruncatedOrInconsistentFilesAreRefused) {
  auto bytes = SerializeHair(HairFile::FromStrands(TwoStrands(), "x"));
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 4);
  auto r = ParseHair(cut, "cut.hair");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("cut.hair"), std::string::npos);
  std::vector<uint8_t> bad = bytes;
  bad[128] = 7;  // first strand claims 7 segments: counts no longer add up
  auto r2 = ParseHair(bad, "bad.hair");
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.status().message().find("add up"), std::string::npos) << r2.status().ToString();
  std::vector<uint8_t> magic = bytes;
  magic[0] = 'X';
  EXPECT_FALSE(ParseHair(magic, "m").ok());
  EXPECT_FALSE(ParseHair(std::vector<uint8_t>(10, 0), "short").ok());
}

TEST(UscData, RoundTripAndTruncation) {
  auto bytes = SerializeUscData(TwoStrands());
  EXPECT_EQ(bytes.size(), 4u + 2 * 4 + 12 * 5);
  auto s = ParseUscData(bytes, "mem");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ((*s)[1].points[1][1], -1.0f);
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 1);
  auto r = ParseUscData(cut, "cut.data");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("strand 1"), std::string::npos) << r.status().ToString();
  std::vector<uint8_t> extra = bytes;
  extra.push_back(0);
  EXPECT_FALSE(ParseUscData(extra, "extra.data").ok());
}

}  // namespace
}  // namespace hair
