// A simulated hair session: the store format, the truth tree, and its depth against the true surface.
#include "common/sim/sim_session.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "common/geometry/depth.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "server/eval/surface_distance.h"
#include "tests/support/test_data.h"

namespace hair::sim {
namespace {

TEST(SimCaptureOptions, DefaultsAreValidOnceTheOutputFolderIsGiven) {
  SimCaptureOptions o;
  EXPECT_NE(o.Validate().message().find("no output folder"), std::string::npos);
  o.out = "/tmp/sim-out";
  EXPECT_TRUE(o.Validate().ok());
  o.threads = -1;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(CalibrationPlanOptions, DefaultsAreValid) { EXPECT_TRUE(CalibrationPlanOptions{}.Validate().ok()); }

class SimSession : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::ScopedTempDir("hair-sim-session");
    RigOptions ro;
    ro.num_stations = 4;
    rig_ = new SimRig(*MakeRig(ro));
    Scene scene = MakeStudio();
    scene.head = *MakeHead({});
    HairOptions ho;
    ho.num_strands = 1500;
    ho.style = HairStyle::kWavy;
    scene.hair = *GrowHair(*scene.head, ho);
    SimCaptureOptions o;
    o.out = tmp_->path();
    o.label = "wavy";
    o.render.dslr = false;
    o.render.depth_frames = 4;
    auto r = WriteSimCapture(*rig_, scene, o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    result_ = new SimCaptureResult(*r);
  }
  static void TearDownTestSuite() {
    delete result_;
    delete rig_;
    delete tmp_;
  }
  static testing::ScopedTempDir* tmp_;
  static SimRig* rig_;
  static SimCaptureResult* result_;
};
testing::ScopedTempDir* SimSession::tmp_ = nullptr;
SimRig* SimSession::rig_ = nullptr;
SimCaptureResult* SimSession::result_ = nullptr;

TEST_F(SimSession, IsAVerifiedSessionInTheStoreFormat) {
  auto v = VerifySession(result_->session_dir);
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  auto m = ReadManifest(result_->session_dir);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->stations.size(), 4u);
  EXPECT_EQ(m->source, "simulator");
  EXPECT_FALSE(m->IsCalibration());
  for (int s = 1; s <= 4; ++s) {
    auto f = LoadStationFrames(result_->session_dir, *m, s);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->depth.width, 640);
    EXPECT_EQ(f->kinect_rgb.width, 640);
    EXPECT_NE(f->devices.Find("depth"), nullptr);
    EXPECT_TRUE(f->dslr_jpeg.empty());  // --no-dslr
  }
  // Nothing of the truth is inside the session.
  for (const auto& e : fs::recursive_directory_iterator(result_->session_dir))
    EXPECT_EQ(e.path().string().find("truth"), std::string::npos) << e.path();
}

TEST_F(SimSession, TruthTreeHoldsRigStrandsHeadMasksAndVisibility) {
  auto rig = ReadRigCalibration(tmp_->path() / "truth" / "rig.yaml");
  ASSERT_TRUE(rig.ok());
  EXPECT_NEAR(ComparePoses(rig->stations[2].rig_from_station, rig_->truth.stations[2].rig_from_station).rotation_deg, 0, 1e-6);
  auto strands = ReadStrandFile(result_->truth_dir / "strands.hair");
  ASSERT_TRUE(strands.ok());
  EXPECT_EQ(strands->size(), 1500u);
  EXPECT_TRUE(fs::exists(result_->truth_dir / "head.ply"));
  EXPECT_TRUE(fs::exists(result_->truth_dir / "station-3" / "hair_mask_depth.png"));
  EXPECT_TRUE(fs::exists(result_->truth_dir / "visibility.json"));
  // Every rendered strand's clump and guide: 1500 strands, 20 to a clump, so 75 guides.
  std::ifstream meta_file(result_->truth_dir / "strands_meta.json");
  auto meta = nlohmann::json::parse(meta_file, nullptr, false);
  ASSERT_FALSE(meta.is_discarded());
  EXPECT_EQ(meta["strands"], 1500);
  EXPECT_EQ(meta["guides"], 75);
  ASSERT_EQ(meta["guide"].size(), 1500u);
  ASSERT_EQ(meta["clump"].size(), 1500u);
  EXPECT_EQ(meta["guide"][0], -1);
  EXPECT_GE(meta["guide"][1499].get<int>(), 0);
  EXPECT_LT(meta["guide"][1499].get<int>(), 75);
}

TEST_F(SimSession, DepthLiesOnTheTrueSurfaceWithinKinectNoise) {
  auto m = ReadManifest(result_->session_dir);
  auto mesh = ReadPly(result_->truth_dir / "head.ply");
  auto strands = ReadStrandFile(result_->truth_dir / "strands.hair");
  ASSERT_TRUE(mesh.ok() && strands.ok());
  eval::TrueSurface surface{{mesh->cloud.points, mesh->triangles}, *strands, 40e-6};
  for (int s : {1, 3}) {
    auto f = LoadStationFrames(result_->session_dir, *m, s);
    const StationCalibration& st = rig_->truth.stations[size_t(s - 1)];
    OrganizedPoints pts = DepthToPoints(st.depth, f->depth);
    PointCloud cloud;
    for (size_t i = 0; i < pts.points.size(); ++i) {
      if (!pts.valid[i]) continue;
      Eigen::Vector3d p = st.rig_from_station * pts.points[i].cast<double>();
      if (p.norm() < 0.25) cloud.points.push_back(p.cast<float>());  // the head and hair, not the backdrop
    }
    ASSERT_GT(cloud.size(), 10000u);
    auto d = eval::DistanceToSurface({}, cloud, surface);
    ASSERT_TRUE(d.ok());
    // 4 averaged frames of sigma 2 mm plus 4 mm disparity steps give about 1.5 mm RMS on smooth
    // surfaces; hair adds wisp width. A misplaced render or a wrong depth intrinsic exceeds 5 mm.
    EXPECT_LT(d->summary.rms_mm, 3.0) << "station " << s << ": " << d->summary.BriefReport();
    EXPECT_LT(d->summary.p95_mm, 5.0) << "station " << s << ": " << d->summary.BriefReport();
  }
}

TEST(CalibrationPlan, EveryBoardIsSeenByTheStationsItWasPlacedFor) {
  auto rig = MakeRig({});
  CalibrationPlanOptions o;
  o.poses_per_pair = 3;
  o.poses_per_station = 2;
  auto plan = PlanCalibrationBoards(*rig, o);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->size(), 4u * 3 + 4u * 2);
  EXPECT_EQ((*plan)[0].stations, (std::vector<int>{1, 2}));
  EXPECT_EQ((*plan)[11].stations, (std::vector<int>{4, 1}));
  EXPECT_EQ((*plan)[12].stations, (std::vector<int>{1}));
  EXPECT_TRUE(CalibrationPlanOptions{}.Validate().ok());
}

}  // namespace
}  // namespace hair::sim
