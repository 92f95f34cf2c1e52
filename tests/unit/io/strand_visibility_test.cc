#include "common/io/strand_visibility.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

TEST(StrandVisibility, ParsesStationsAndBits) {
  auto v = ParseStrandVisibility(R"({"station-1": {"strands": ["0110", "1"], "visible_points": 3},
                                     "station-12": {"strands": ["0000", "0"]}, "note": 1})",
                                 "vis.json");
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ASSERT_EQ(v->size(), 2u);
  ASSERT_EQ(v->at(1).size(), 2u);
  EXPECT_EQ(v->at(1)[0], (std::vector<uint8_t>{0, 1, 1, 0}));
  EXPECT_EQ(v->at(1)[1], (std::vector<uint8_t>{1}));
  EXPECT_EQ(v->at(12)[0].size(), 4u);
}

TEST(StrandVisibility, RefusesWhatIsNotVisibility) {
  auto bad_bit = ParseStrandVisibility(R"({"station-2": {"strands": ["01x"]}})", "vis.json");
  ASSERT_FALSE(bad_bit.ok());
  EXPECT_NE(bad_bit.status().message().find("station-2, strand 0, point 2"), std::string::npos) << bad_bit.status().message();
  EXPECT_FALSE(ParseStrandVisibility(R"({"station-x": {"strands": []}})", "vis.json").ok());
  EXPECT_FALSE(ParseStrandVisibility(R"({"station-1": {"strands": [1]}})", "vis.json").ok());
  EXPECT_FALSE(ParseStrandVisibility(R"({"other": 1})", "vis.json").ok());
  EXPECT_FALSE(ParseStrandVisibility("[", "vis.json").ok());
}

}  // namespace
}  // namespace hair
