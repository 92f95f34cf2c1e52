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
TEST(RigCalibrationFile, LinesThatHangOpenCvsParserAreRefusedFirst) {
  testing::ScopedTempDir tmp;
  std::ofstream(tmp.path() / "dashes.yaml") << "%YAML:1.0\n---\n a: 1\n--8-\n\n";
  auto r = ReadRigCalibration(tmp.path() / "dashes.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 4 is not one the rig writer writes (a key, a '-' item, or inside a '[' sequence a row of numbers): '--8-'"), std::string::npos) << r.status().ToString();
  std::ofstream(tmp.path() / "bare.yaml") << "%YAML:1.0\n---\n a: 1\ns-8-\n\n";
  EXPECT_FALSE(ReadRigCalibration(tmp.path() / "bare.yaml").ok());
  std::ofstream(tmp.path() / "two.yaml") << "%YAML:1.0\n---\na: 1\n---\nb: 2\n";
  r = ReadRigCalibration(tmp.path() / "two.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 4 starts a new YAML document"), std::string::npos) << r.status().ToString();
  // A sequence item holding a flow's end, and one starting with '@' (found by the fuzzer: the
  // parser never returned).
  std::ofstream(tmp.path() / "item.yaml") << "%YAML:1.0\n---\n i:\n  - cv003 ]\ni:\n   - @0\n";
  r = ReadRigCalibration(tmp.path() / "item.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 4 is not one the rig writer writes (a key, a '-' item, or inside a '[' sequence a row of numbers): '- cv003 ]'"), std::string::npos)
      << r.status().ToString();
  // A lone ']' outside a sequence, and a sequence left open (the first hung the parser too).
  std::ofstream(tmp.path() / "close.yaml") << "%YAML:1.0\n---\n   - lai0\n]\n-\n";
  r = ReadRigCalibration(tmp.path() / "close.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 4 is not one the rig writer writes"), std::string::npos) << r.status().ToString();
  std::ofstream(tmp.path() / "open.yaml") << "%YAML:1.0\n---\ndata: [ 1., 2.,\n   3.,\n";
  r = ReadRigCalibration(tmp.path() / "open.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("the sequence opened on line 3 is not closed"), std::string::npos) << r.status().ToString();
  std::ofstream(tmp.path() / "key_in_flow.yaml") << "%YAML:1.0\n---\ndata: [ 1., 2.,\n   a: 3 ]\n";
  r = ReadRigCalibration(tmp.path() / "key_in_flow.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 4 continues the sequence opened on line 3 but is not a row of numbers"), std::string::npos)
      << r.status().ToString();
  RigCalibration rig = Sample();
  rig.stations[0].depth.distortion = {-0.25, -0.125, -0.001, -0.002, -0.05};
  // Strings the writer quotes and escapes still read back.
  rig.source = "hair-calibrate 0.1.0 (build: 7, \"night\" run) \\ [a]";
  rig.sessions = {"20261213T183700Z-calib-0", "calib.1_b"};
  ASSERT_TRUE(WriteRigCalibration(tmp.path() / "negative.yaml", rig).ok());
  auto back = ReadRigCalibration(tmp.path() / "negative.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_DOUBLE_EQ(back->stations[0].depth.distortion[0], -0.25);
  EXPECT_EQ(back->source, rig.source);
  EXPECT_EQ(back->sessions, rig.sessions);
}

}  // namespace
}  // namespace hair
