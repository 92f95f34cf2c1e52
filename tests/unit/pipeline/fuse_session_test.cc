// The fusion stage's I/O (server/pipeline/fuse_session.h): a stored hair session's stations as
// fusion inputs, the errors that name what is wrong with a session, and the reconstruction folder.
#include "server/pipeline/fuse_session.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/io/session_store.h"
#include "tests/unit/pipeline/sim_sessions.h"

namespace hair::pipeline {
namespace {

namespace fs = std::filesystem;

class FuseSession : public testing::SimSessionsTest {
 protected:
  fs::path HairCopy() { return testing::CopySession(Hair(), scratch_.path()); }
  testing::ScopedTempDir scratch_{"hair-fuse-session"};
};

TEST_F(FuseSession, LoadsEveryStationOfAHairSession) {
  auto in = LoadFusionInputs(Hair(), 2);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  EXPECT_EQ(in->session_name, Hair().filename().string());
  EXPECT_TRUE(in->skipped.empty());
  ASSERT_EQ(in->stations.size(), 4u);
  auto manifest = ReadManifest(Hair());
  ASSERT_TRUE(manifest.ok());
  for (int i = 0; i < 4; ++i) {
    const fusion::StationInput& s = in->stations[size_t(i)];
    EXPECT_EQ(s.station_id, i + 1);
    EXPECT_EQ(s.depth.width, 640);
    EXPECT_EQ(s.depth.height, 480);
    // The depth counts are in the unit the manifest records, not OpenNI's millimetres.
    EXPECT_EQ(s.depth.unit_m, manifest->depth_unit_m);
    EXPECT_EQ(s.depth.unit_m, kSessionDepthUnitM);
    // The head fills a good part of every view, about 1.2 m away.
    size_t near = 0;
    for (uint16_t d : s.depth.data) near += d != 0 && d * s.depth.unit_m > 1.0 && d * s.depth.unit_m < 1.4;
    EXPECT_GT(near, 10000u) << "station " << s.station_id;
    EXPECT_EQ(s.kinect_rgb.width, 640);
    EXPECT_EQ(s.kinect_rgb.rgb.size(), 640u * 480u * 3u);
    EXPECT_FALSE(s.dslr) << "the session has no dslr.jpg";
  }
}

TEST_F(FuseSession, ACalibrationSessionIsRefused) {
  auto in = LoadFusionInputs(Calibration(), 2);
  ASSERT_FALSE(in.ok());
  EXPECT_EQ(in.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(in.status().message().find(Calibration().string()), std::string::npos) << in.status().message();
  EXPECT_NE(in.status().message().find("a calibration session; fusion needs a hair session"), std::string::npos) << in.status().message();
}

TEST_F(FuseSession, AFolderThatIsNoSessionIsNamed) {
  auto in = LoadFusionInputs(scratch_.path(), 2);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(in.status().message().find((scratch_.path() / "manifest.json").string()), std::string::npos) << in.status().message();
}

TEST_F(FuseSession, AMissingStationFolderIsNamed) {
  const fs::path copy = HairCopy();
  fs::remove_all(copy / "station-3");
  auto in = LoadFusionInputs(copy, 2);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(in.status().message().find((copy / "station-3").string()), std::string::npos) << in.status().message();
}

TEST_F(FuseSession, ACorruptDepthPngIsNamed) {
  const fs::path copy = HairCopy();
  testing::Corrupt(copy / "station-2" / "depth.png");
  auto in = LoadFusionInputs(copy, 2);
  ASSERT_FALSE(in.ok());
  EXPECT_EQ(in.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(in.status().message().find((copy / "station-2" / "depth.png").string()), std::string::npos) << in.status().message();
}

TEST_F(FuseSession, StationsTheManifestMarksMissingAreSkippedWithTheirReason) {
  const fs::path copy = HairCopy();
  auto m = ReadManifest(copy);
  ASSERT_TRUE(m.ok());
  for (auto& s : m->stations)
    if (s.station_id == 3) s.present = false, s.missing_reason = "no heartbeat for 5 s";
  ASSERT_TRUE(WriteFileAtomic(copy / "manifest.json", ManifestToJson(*m)).ok());
  fs::remove_all(copy / "station-3");
  auto in = LoadFusionInputs(copy, 2);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  EXPECT_EQ(in->skipped, std::vector<std::string>{"station 3: no heartbeat for 5 s"});
  ASSERT_EQ(in->stations.size(), 3u);
  EXPECT_EQ(in->stations[2].station_id, 4);

  for (auto& s : m->stations) s.present = false, s.missing_reason.clear();
  ASSERT_TRUE(WriteFileAtomic(copy / "manifest.json", ManifestToJson(*m)).ok());
  auto none = LoadFusionInputs(copy, 2);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(none.status().message().find("no station is present"), std::string::npos) << none.status().message();
}

// Fusion decodes only the part of dslr.jpg it needs, later; the reader names the file when the
// JPEG turns out to be corrupt.
TEST_F(FuseSession, TheDslrReaderDecodesRegionsAndNamesACorruptJpeg) {
  const fs::path copy = HairCopy();
  ColorImage still(64, 48);
  std::fill(still.rgb.begin(), still.rgb.end(), uint8_t(200));
  auto jpeg = EncodeColorJpeg(still, 90);
  ASSERT_TRUE(jpeg.ok());
  ASSERT_TRUE(WriteFileAtomic(copy / "station-1" / "dslr.jpg", *jpeg).ok());
  testing::Corrupt(copy / "station-2" / "dslr.jpg");
  auto in = LoadFusionInputs(copy, 2);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  ASSERT_TRUE(in->stations[0].dslr);
  auto region = in->stations[0].dslr(16, 16, 16, 16);
  ASSERT_TRUE(region.ok()) << region.status().ToString();
  EXPECT_EQ(region->full_width, 64);
  EXPECT_EQ(region->full_height, 48);
  EXPECT_GE(region->width, 16);
  EXPECT_NEAR(region->pixels[0], 200, 3);
  ASSERT_TRUE(in->stations[1].dslr);
  auto bad = in->stations[1].dslr(0, 0, 16, 16);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find((copy / "station-2" / "dslr.jpg").string()), std::string::npos) << bad.status().message();
  EXPECT_FALSE(in->stations[2].dslr);
}

TEST(FaceCascade, AMissingFileNamesTheDebianPackage) {
  auto c = ReadFaceCascade("/nonexistent/haarcascade.xml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("/nonexistent/haarcascade.xml"), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find("opencv-data"), std::string::npos) << c.status().message();
}

TEST_F(FuseSession, WritesTheReconstructionFolderItCreates) {
  auto in = LoadFusionInputs(Hair(), 2);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  fusion::FusionResult r;
  r.rig = sessions_->rig().truth;
  r.fused.points = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(0.1f, 0, 0)};
  const fs::path out = scratch_.path() / "reconstruction" / "nested";
  ASSERT_TRUE(WriteFusionOutputs(out, r, *in).ok());
  for (const char* f : {"fused.ply", "fusion.json", "rig-fused.yaml"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  auto text = ReadFileText(out / "fusion.json");
  ASSERT_TRUE(text.ok());
  auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["session"], in->session_name);
  EXPECT_TRUE(j["skipped_stations"].empty());
  auto rig = ReadRigCalibration(out / "rig-fused.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  EXPECT_EQ(rig->stations.size(), 4u);

  // A path through a regular file cannot be a folder.
  ASSERT_TRUE(WriteFileAtomic(scratch_.path() / "a-file", std::string("x")).ok());
  Status s = WriteFusionOutputs(scratch_.path() / "a-file" / "out", r, *in);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find("cannot create the output folder"), std::string::npos) << s.message();
}

// Fusion from the true rig proposes no move past the drift thresholds; with station 3 moved 1 cm
// along its optical axis and tilted 1 deg, fusion.json and the summary name station 3 and how far.
TEST_F(FuseSession, AMovedStationIsNamedInADriftWarningAndATrueRigIsNot) {
  auto in = LoadFusionInputs(Hair(), 2);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  fusion::FusionOptions o;
  o.background = fusion::BackgroundMethod::kVolume;
  o.dslr_texture = false;
  const RigCalibration truth = sessions_->rig().truth;
  auto calibrated = fusion::FuseStations(o, truth, in->stations);
  ASSERT_TRUE(calibrated.ok()) << calibrated.status().ToString();
  EXPECT_TRUE(calibrated->summary.drift_warnings.empty()) << calibrated->summary.drift_warnings.front();
  for (const auto& st : calibrated->summary.stations) {
    EXPECT_TRUE(st.drift.computed) << st.station_id;
    EXPECT_FALSE(st.drift.warning) << st.station_id << ": " << st.drift.refined_vs_given.rotation_deg << " deg";
    // Whether or not the refinement was kept, it proposed no move past the thresholds.
    EXPECT_LE(st.drift.refined_vs_given.rotation_deg, o.drift_warning_deg) << st.station_id;
    EXPECT_LE(st.drift.refined_vs_given.translation_m, o.drift_warning_m) << st.station_id;
    // The registration's information: ratios to the largest, ascending, the largest 1.
    const auto& ob = st.observability;
    ASSERT_TRUE(ob.computed) << st.station_id;
    EXPECT_NEAR(ob.eigen_ratios[5], 1.0, 1e-12);
    for (int k = 0; k < 5; ++k) EXPECT_LE(ob.eigen_ratios[k], ob.eigen_ratios[k + 1]);
    EXPECT_EQ(ob.min_eigen_ratio, ob.eigen_ratios[0]);
    EXPECT_EQ(ob.determined, ob.min_eigen_ratio >= o.determined_min_eigen_ratio);
    EXPECT_GT(ob.size_m, 0.02);
    EXPECT_FALSE(ob.Describe().empty());
  }
  auto j0 = nlohmann::json::parse(FusionSummaryJson(*calibrated, *in));
  EXPECT_EQ(j0["recalibrate"], false);
  EXPECT_TRUE(j0["drift_warnings"].empty());

  RigCalibration moved = truth;
  for (auto& s : moved.stations)
    if (s.station_id == 3) {
      const RigidTransform& p = s.rig_from_station;
      const Eigen::Matrix3d tilt(Eigen::AngleAxisd(1.0 * M_PI / 180, p.R().col(0)));
      s.rig_from_station = RigidTransform(tilt * p.R(), p.translation + 0.01 * p.R().col(2));
    }
  auto r = fusion::FuseStations(o, moved, in->stations);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& sum = r->summary;
  ASSERT_TRUE(sum.refined) << sum.decision;
  ASSERT_FALSE(sum.drift_warnings.empty()) << sum.decision;
  bool named = false;
  for (const auto& w : sum.drift_warnings) named = named || w.find("station 3 calibration moved") != std::string::npos;
  EXPECT_TRUE(named) << sum.drift_warnings.front();
  EXPECT_TRUE(sum.stations[2].drift.warning);
  EXPECT_GT(sum.stations[2].drift.refined_vs_given.translation_m, o.drift_warning_m);
  EXPECT_NE(sum.BriefReport().find("DRIFT: station 3"), std::string::npos) << sum.BriefReport();
  auto j = nlohmann::json::parse(FusionSummaryJson(*r, *in));
  EXPECT_EQ(j["recalibrate"], true);
  ASSERT_FALSE(j["drift_warnings"].empty());
  EXPECT_EQ(j["stations"][2]["drift"]["warning"], true);
  EXPECT_GT(j["stations"][2]["drift"]["refined_vs_given_mm"].get<double>(), 5.0);
  EXPECT_TRUE(j["stations"][2]["observability"].contains("min_eigen_ratio"));
}

}  // namespace
}  // namespace hair::pipeline
