#include "common/io/rig_calibration.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/io/file_util.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

RigCalibration Sample() {
  RigCalibration rig;
  rig.source = "test";
  rig.sessions = {"a", "b"};
  rig.residuals["rgb_reprojection_rms_px"] = 0.21;
  rig.loop_closure_rotation_deg = 0.12;
  rig.loop_closure_translation_mm = 1.5;
  for (int i = 1; i <= 2; ++i) {
    StationCalibration s;
    s.station_id = i;
    s.depth = {640, 480, 580, 581, 309.5, 231.5, {0, 0, 0, 0, 0}};
    s.ir = {640, 480, 580, 581, 314.5, 235.5, {0, 0, 0, 0, 0}};
    s.rgb = {640, 480, 525, 525, 319.5, 239.5, {0.04, -0.09, 0.001, 0, 0.002}};
    s.dslr = {4752, 3168, 4264, 4264, 2375.5, 1583.5, {-0.06, 0.03, 0, 0, 0}};
    s.ir_to_depth_offset_px = {5, 4};
    s.rgb_from_depth = RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY())), Eigen::Vector3d(-0.025, 0, 0));
    s.rig_from_station = RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(i * 0.7, Eigen::Vector3d::UnitY())), Eigen::Vector3d(i, 0.05, 1.2));
    rig.stations.push_back(s);
  }
  return rig;
}

TEST(RigCalibrationFile, RoundTripsEveryField) {
  testing::ScopedTempDir tmp;
  RigCalibration rig = Sample();
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "rig.yaml", rig).ok());
  auto back = ReadRigCalibration(tmp.path() / "rig.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->stations.size(), 2u);
  const auto& a = rig.stations[1];
  const auto& b = back->stations[1];
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.dslr, b.dslr);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_NEAR(ComparePoses(a.rig_from_station, b.rig_from_station).rotation_deg, 0, 1e-9);
  EXPECT_NEAR(ComparePoses(a.rig_from_station, b.rig_from_station).translation_m, 0, 1e-12);
  EXPECT_NEAR(ComparePoses(a.rgb_from_depth, b.rgb_from_depth).rotation_deg, 0, 1e-9);
  EXPECT_EQ(b.ir_to_depth_offset_px, a.ir_to_depth_offset_px);
  EXPECT_DOUBLE_EQ(back->residuals.at("rgb_reprojection_rms_px"), 0.21);
  EXPECT_DOUBLE_EQ(back->loop_closure_translation_mm, 1.5);
  EXPECT_EQ(back->sessions, rig.sessions);
}

TEST(RigCalibrationFile, RejectsWrongOrBrokenFiles) {
  testing::ScopedTempDir tmp;
  std::ofstream(tmp.path() / "other.yaml") << "%YAML:1.0\n---\nformat: \"something else\"\n";
  auto r = ReadRigCalibration(tmp.path() / "other.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("hair-rig calibration"), std::string::npos);

  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "rig.yaml", Sample()).ok());
  auto text = ReadFileText(tmp.path() / "rig.yaml");
  ASSERT_TRUE(text.ok());
  std::string cut = text->substr(0, text->size() / 2);
  std::ofstream(tmp.path() / "cut.yaml") << cut;
  EXPECT_FALSE(ReadRigCalibration(tmp.path() / "cut.yaml").ok());
  EXPECT_EQ(ReadRigCalibration(tmp.path() / "none.yaml").status().code(), StatusCode::kNotFound);
}

// Lines OpenCV 4.6's YAML parser never returns on (both found by the rig_yaml fuzz target) are
// refused before it reads them, naming the line; the file the writer writes, with its negative
// numbers at the start of continuation lines, still reads.
// Files on which OpenCV 4.6's YAML parser never returns (the rig_yaml fuzz target found each
// shape), refused before it sees them, each with the line and what is wrong with it.
TEST(RigCalibrationFile, LinesThatHangOpenCvsParserAreRefusedFirst) {
  testing::ScopedTempDir tmp;
  auto refused = [&](const std::string& name, const std::string& text, const std::string& why) {
    std::ofstream(tmp.path() / name) << text;
    auto r = ReadRigCalibration(tmp.path() / name);
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_NE(r.status().message().find(why), std::string::npos) << name << ": " << r.status().ToString();
  };
  const std::string shape = " is not one the rig writer writes (a key, a '-' item, or inside a '[' sequence a row of numbers): ";
  // Bare lines after an indented key.
  refused("dashes.yaml", "%YAML:1.0\n---\n a: 1\n--8-\n\n", "line 3 is indented by 1, which is no open block's indentation (0)");
  refused("dashes_below.yaml", "%YAML:1.0\na: 1\n", "the second line is not '---'");
  refused("bare.yaml", "%YAML:1.0\n---\na:\n   b: 1\ns-8-\n\n", "line 5" + shape + "'s-8-'");
  refused("two.yaml", "%YAML:1.0\n---\na: 1\n---\nb: 2\n", "line 4 starts a new YAML document");
  // A sequence item holding a flow's end or starting with '@', and a lone ']' outside a sequence.
  refused("item.yaml", "%YAML:1.0\n---\ni:\n   - cv003 ]\n", "line 4" + shape + "'- cv003 ]'");
  refused("at.yaml", "%YAML:1.0\n---\ni:\n   - @0\n", "line 4" + shape + "'- @0'");
  refused("close.yaml", "%YAML:1.0\n---\ns:\n   - lai0\n]\n", "line 5" + shape + "']'");
  // Back out to an indentation no block has, keys and items in one block, a value not indented.
  refused("dedent.yaml", "%YAML:1.0\n---\na: 1\nb:\n    - 1\n  - 2\n", "line 6 is indented by 2, which is no open block's indentation (0)");
  refused("mixed.yaml", "%YAML:1.0\n---\nb:\n   - 1\n   c: 2\n", "line 5 mixes keys and '-' items in one block");
  refused("flat.yaml", "%YAML:1.0\n---\nb:\nc: 1\n", "line 4 should be indented under line 3, whose value it is");
  refused("ends.yaml", "%YAML:1.0\n---\nb:\n", "line 3 has no value: the file ends before it");
  refused("empty_alone.yaml", "%YAML:1.0\n---\n[]\n", "line 3 is an empty '[]' that is not the value of the key or '-' above it");
  refused("after_empty.yaml", "%YAML:1.0\n---\nb:\n   []\n   c: 1\n", "line 5 follows an empty '[]' or '{}' in its block");
  // Sequences: one left open, a key inside one.
  refused("open.yaml", "%YAML:1.0\n---\ndata: [ 1., 2.,\n   3.,\n", "the sequence opened on line 3 is not closed");
  refused("key_in_flow.yaml", "%YAML:1.0\n---\ndata: [ 1., 2.,\n   a: 3 ]\n", "line 4 continues the sequence opened on line 3 but is not a row of numbers");
  // What the writer writes for empty sequences and maps passes the check: "key:" or "-" with "[]" or "{}" below.
  std::ofstream(tmp.path() / "empties.yaml") << "%YAML:1.0\n---\nformat: hair-rig calibration\nformat_version: 1\nstations:\n   []\nresiduals:\n   {}\n";
  auto empties = ReadRigCalibration(tmp.path() / "empties.yaml");
  ASSERT_FALSE(empties.ok());
  EXPECT_NE(empties.status().message().find("'stations' must be a non-empty list"), std::string::npos)
      << "the line check lets it through and the reader says what is missing: " << empties.status().ToString();
  RigCalibration rig = Sample();
  rig.stations[0].depth.distortion = {-0.25, -0.125, -0.001, -0.002, -0.05};
  // Strings the writer quotes and escapes still read back.
  rig.source = "hair-calibrate 0.1.0 (build: 7, \"night\" run) \\ [a]";
  rig.sessions = {"20261213T183700Z-calib-0", "/data/sessions/20261213T183700Z-calib-1", "/data/My Sessions/[x]", "{b"};
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "negative.yaml", rig).ok());
  auto back = ReadRigCalibration(tmp.path() / "negative.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_DOUBLE_EQ(back->stations[0].depth.distortion[0], -0.25);
  EXPECT_EQ(back->source, rig.source);
  EXPECT_EQ(back->sessions, rig.sessions);
  // Bare strings may start with any character the writer leaves bare there (a path's '/').
  rig.source = "(night run) hair-calibrate/b;c";
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "bare.yaml", rig).ok());
  back = ReadRigCalibration(tmp.path() / "bare.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->source, rig.source);
  // A source that starts with '{' was written as a map by OpenCV's << (found by the fuzzer).
  rig.source = "{!!}hair-calibrate 0.1.0";
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "brace.yaml", rig).ok());
  back = ReadRigCalibration(tmp.path() / "brace.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->source, rig.source);
  // One that starts with a quote the writer would write as it is: refused, on both sides.
  rig.source = "\"x\"";
  EXPECT_NE(WriteRigCalibration(tmp.path() / "quote.yaml", rig).message().find("'source' starts with a quote"), std::string::npos);
  // Tabs and line breaks are written as escapes and read back; another control character would be
  // a \x escape, which OpenCV does not read back: refused on writing.
  rig.source = "night\trun\nhair-calibrate\r";
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "tab.yaml", rig).ok());
  back = ReadRigCalibration(tmp.path() / "tab.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->source, rig.source);
  // A trailing space: OpenCV writes the string bare and reads it back without the space.
  rig.source = "hair-calibrate ";
  EXPECT_NE(WriteRigCalibration(tmp.path() / "space.yaml", rig).message().find("'source' starts with a quote or ends with a space"), std::string::npos);
  rig.source = "night\x02run";
  EXPECT_NE(WriteRigCalibration(tmp.path() / "control.yaml", rig).message().find("'source' holds a control character"), std::string::npos);
}

// Of OpenCV's escapes in a quoted string only those that read back as written are taken (the
// rig_yaml fuzz target found "2026-1\2-13T18:37:45Z", which read differently after a write).
TEST(RigCalibrationFile, EscapesThatDoNotReadBackAreRefused) {
  testing::ScopedTempDir tmp;
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "rig.yaml", Sample()).ok());
  auto text = ReadFileText(tmp.path() / "rig.yaml");
  ASSERT_TRUE(text.ok());
  const size_t at = text->find("source: ");
  ASSERT_NE(at, std::string::npos);
  const size_t end = text->find('\n', at);
  auto with_source = [&](const std::string& name, const std::string& value) {
    std::string t = *text;
    t.replace(at, end - at, "source: \"" + value + "\"");
    std::ofstream(tmp.path() / name) << t;
    return ReadRigCalibration(tmp.path() / name);
  };
  for (const std::string bad : {"2026-1\\2-13", "a\\x41b", "a\\qb", "a\\101"}) {
    auto r = with_source("bad.yaml", bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("is not one the rig writer writes"), std::string::npos) << r.status().ToString();
  }
  // A quoted trailing space reads, but would be written bare and read back without it.
  auto space = with_source("space.yaml", "hair-calibrate ");
  ASSERT_FALSE(space.ok());
  EXPECT_NE(space.status().message().find("'source' starts with a quote or ends with a space"), std::string::npos) << space.status().ToString();
  for (const auto& [good, read] : std::vector<std::pair<std::string, std::string>>{
           {"a\\\\b", "a\\b"}, {"a\\\"b", "a\"b"}, {"a\\'b", "a'b"}, {"a\\tb\\nc\\r", "a\tb\nc\r"}}) {
    auto r = with_source("good.yaml", good);
    ASSERT_TRUE(r.ok()) << good << ": " << r.status().ToString();
    EXPECT_EQ(r->source, read) << good;
  }
}

}  // namespace
}  // namespace hair
