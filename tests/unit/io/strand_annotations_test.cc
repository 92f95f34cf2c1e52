#include "common/io/strand_annotations.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/support/test_data.h"

namespace hair {
namespace {

// One valid file: two views, the second with a crop box, strands with 2 and 3 points.
std::string ValidJson() {
  return R"({"format": "hair-rig strand annotations", "version": 1, "session": "s1", "image_space": "dslr",
    "truth": {"ignored": true},
    "views": [
      {"station": 1, "image": "station-1/dslr.jpg", "width": 100, "height": 50,
       "strands": [{"id": 0, "points": [[-0.5, -0.5], [99.5, 49.5]]}, {"id": 4, "points": [[1, 2], [3, 4], [5.25, 6.5]]}]},
      {"station": 3, "image": "station-3/dslr.jpg", "width": 100, "height": 50, "crop_box": [10, 5, 90, 45],
       "strands": []}]})";
}

// ValidJson with one substring replaced (the substring must be there).
std::string Edited(const std::string& from, const std::string& to) {
  std::string s = ValidJson();
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

// The parse of text fails and the message contains every one of parts.
void ExpectError(const std::string& text, std::initializer_list<const char*> parts) {
  auto r = ParseStrandAnnotations(text);
  ASSERT_FALSE(r.ok()) << "parsed, expected an error mentioning " << *parts.begin();
  for (const char* p : parts) EXPECT_NE(r.status().message().find(p), std::string::npos) << "'" << p << "' not in: " << r.status().message();
}

TEST(StrandAnnotations, ParsesValidFile) {
  auto r = ParseStrandAnnotations(ValidJson());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->session, "s1");
  ASSERT_EQ(r->views.size(), 2u);
  ASSERT_NE(r->View(1), nullptr);
  EXPECT_EQ(r->View(2), nullptr);
  EXPECT_FALSE(r->View(1)->crop_box.has_value());
  ASSERT_TRUE(r->View(3)->crop_box.has_value());
  EXPECT_EQ((*r->View(3)->crop_box)[2], 90);
  ASSERT_EQ(r->View(1)->strands.size(), 2u);
  EXPECT_EQ(r->View(1)->strands[1].id, 4);
  ASSERT_EQ(r->View(1)->strands[1].points_px.size(), 3u);
  EXPECT_DOUBLE_EQ(r->View(1)->strands[1].points_px[2][0], 5.25);
  EXPECT_DOUBLE_EQ(r->View(1)->strands[1].points_px[2][1], 6.5);
}

TEST(StrandAnnotations, RoundTripsThroughFile) {
  testing::ScopedTempDir tmp;
  StrandAnnotations a;
  a.session = "wavy";
  AnnotationView v;
  v.station = 2;
  v.image = "station-2/dslr.jpg";
  v.width = 4752;
  v.height = 3168;
  v.crop_box = std::array<int, 4>{100, 200, 3000, 2000};
  v.strands.push_back({7, {{10.125, 20.5}, {30.0, 40.75}, {4751.5, 3167.5}}});
  v.strands.push_back({9, {{0, 0}, {1, 1}}});
  a.views.push_back(v);
  v.station = 4;
  v.crop_box.reset();
  v.strands.pop_back();
  a.views.push_back(v);
  ASSERT_TRUE(WriteStrandAnnotations(tmp.path() / "a.json", a).ok());
  auto back = ReadStrandAnnotations(tmp.path() / "a.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->session, "wavy");
  ASSERT_EQ(back->views.size(), 2u);
  EXPECT_EQ(back->views[0].station, 2);
  EXPECT_EQ(back->views[0].image, "station-2/dslr.jpg");
  EXPECT_EQ(back->views[0].width, 4752);
  EXPECT_EQ(back->views[0].height, 3168);
  EXPECT_EQ(back->views[0].crop_box, a.views[0].crop_box);
  EXPECT_FALSE(back->views[1].crop_box.has_value());
  ASSERT_EQ(back->views[0].strands.size(), 2u);
  EXPECT_EQ(back->views[0].strands[0].id, 7);
  EXPECT_EQ(back->views[0].strands[0].points_px, a.views[0].strands[0].points_px);  // doubles print exactly
  EXPECT_EQ(back->views[1].strands.size(), 1u);
  // The writer refuses what the reader would refuse, and leaves no file.
  a.views[1].station = 2;
  EXPECT_FALSE(WriteStrandAnnotations(tmp.path() / "b.json", a).ok());
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "b.json"));
}

TEST(StrandAnnotations, ReadNamesTheFile) {
  testing::ScopedTempDir tmp;
  std::ofstream(tmp.path() / "bad.json") << Edited("\"version\": 1", "\"version\": 2");
  auto r = ReadStrandAnnotations(tmp.path() / "bad.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("bad.json"), std::string::npos) << r.status().message();
  EXPECT_FALSE(ReadStrandAnnotations(tmp.path() / "missing.json").ok());
}

TEST(StrandAnnotations, RejectsWrongFormatOrVersion) {
  ExpectError("[1, 2]", {"expected an object"});
  ExpectError("{not json", {"not valid JSON"});
  ExpectError(Edited("hair-rig strand annotations", "hair-rig strands"), {"format 'hair-rig strands'", "expected 'hair-rig strand annotations'"});
  ExpectError(Edited("\"version\": 1", "\"version\": 2"), {"version 2", "knows version 1"});
  ExpectError(Edited("\"version\": 1", "\"version\": \"1\""), {"'version' is a string", "expected an integer"});
  ExpectError(Edited("\"image_space\": \"dslr\"", "\"image_space\": \"kinect_rgb\""), {"image_space 'kinect_rgb'", "expected 'dslr'"});
}

TEST(StrandAnnotations, RejectsDuplicateStation) {
  ExpectError(Edited("\"station\": 3", "\"station\": 1"), {"view 1 (station 1)", "second view", "one view per station"});
}

TEST(StrandAnnotations, RejectsPointOutsideImage) {
  ExpectError(Edited("[99.5, 49.5]", "[99.5, 49.6]"),
              {"view 0 (station 1), strand 0 (id 0), point 1", "(99.50, 49.60)", "outside the 100 x 50 image"});
  ExpectError(Edited("[-0.5, -0.5]", "[-0.6, 0]"), {"strand 0 (id 0), point 0", "outside"});
}

TEST(StrandAnnotations, RejectsFewerThanTwoPoints) {
  ExpectError(Edited("[[1, 2], [3, 4], [5.25, 6.5]]", "[[1, 2]]"), {"station 1), strand 1 (id 4)", "1 point(s)", "at least 2"});
  ExpectError(Edited("[[1, 2], [3, 4], [5.25, 6.5]]", "[]"), {"strand 1 (id 4)", "0 point(s)"});
}

TEST(StrandAnnotations, RejectsNonNumbers) {
  ExpectError(Edited("[3, 4]", "[3, \"4\"]"), {"strand 1 (id 4), point 1", "string", "expected numbers"});
  ExpectError(Edited("[3, 4]", "[3]"), {"strand 1 (id 4), point 1", "expected [x, y]"});
  ExpectError(Edited("\"id\": 4", "\"id\": 4.5"), {"view 0 (station 1), strand 1", "'id' is a number", "expected an integer"});
  ExpectError(Edited("\"width\": 100", "\"width\": \"100\""), {"view 0 (station 1)", "'width' is a string"});
  ExpectError(Edited("\"station\": 1", "\"station\": null"), {"view 0", "'station' is a null"});
  ExpectError(Edited("[10, 5, 90, 45]", "[10, 5, 90.5, 45]"), {"station 3", "crop_box[2]", "expected an integer"});
}

TEST(StrandAnnotations, RejectsCropBoxOutsideImage) {
  ExpectError(Edited("[10, 5, 90, 45]", "[10, 5, 91, 45]"), {"view 1 (station 3)", "crop_box [10, 5, 91, 45]", "not inside the 100 x 50 image"});
  ExpectError(Edited("[10, 5, 90, 45]", "[-1, 5, 10, 10]"), {"station 3", "crop_box"});
  ExpectError(Edited("[10, 5, 90, 45]", "[10, 5, 0, 10]"), {"station 3", "crop_box"});
  ExpectError(Edited("[10, 5, 90, 45]", "[10, 5, 90]"), {"station 3", "expected [x, y, w, h]"});
}

TEST(StrandAnnotations, RejectsDuplicateStrandIds) {
  ExpectError(Edited("\"id\": 4", "\"id\": 0"), {"view 0 (station 1), strand 1 (id 0)", "used twice", "unique ids"});
}

}  // namespace
}  // namespace hair
