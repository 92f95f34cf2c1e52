// Zhang intrinsics (server/calib/intrinsics) against the simulator's truth: chessboards rendered
// into a station's Kinect RGB camera at known poses, detected and calibrated.
#include "server/calib/intrinsics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/core/units.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"

namespace hair::calib {
namespace {

TEST(IntrinsicsOptions, DefaultsAreValid) { EXPECT_TRUE(IntrinsicsOptions{}.Validate().ok()); }

TEST(IntrinsicsOptions, TooFewViewsOrNoRmsLimitAreRefused) {
  IntrinsicsOptions o;
  o.min_views = 2;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_rms_px = 0;
  EXPECT_FALSE(o.Validate().ok());
}

// Board views from station 1's Kinect RGB camera: the board 0.7-0.9 m in front of it, turned
// about both image axes so that the focal length and the principal point are observable.
class RenderedViews : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto rig = sim::MakeRig({});
    ASSERT_TRUE(rig.ok()) << rig.status().ToString();
    truth_ = new StationCalibration(rig->truth.stations[0]);
    views_ = new std::vector<BoardView>;
    sim::Scene scene = sim::MakeStudio();
    sim::StationRenderOptions ro;
    ro.dslr = false;
    ro.depth_frames = 1;
    const RigidTransform rig_from_rgb = truth_->rig_from_station * truth_->rgb_from_depth.Inverse();
    const double tilts[][3] = {{0, 0, 0.80}, {25, 0, 0.75}, {-25, 0, 0.85}, {0, 25, 0.80}, {0, -25, 0.70}, {18, 18, 0.90}, {-18, -15, 0.80}};
    int k = 0;
    for (const auto& t : tilts) {
      sim::Board b;
      const Eigen::Matrix3d r =
          (Eigen::AngleAxisd(DegToRad(t[0]), Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(DegToRad(t[1]), Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      const Eigen::Vector4d e = b.Extent();
      const Eigen::Vector3d centre(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0);
      b.rig_from_board = rig_from_rgb * RigidTransform(r, Eigen::Vector3d(0, 0, t[2]) - r * centre);
      scene.board = b;
      ro.seed = uint64_t(++k);
      auto cap = sim::RenderStation(scene, *truth_, ro);
      ASSERT_TRUE(cap.ok()) << cap.status().ToString();
      const ColorImage& c = cap->kinect_rgb;
      std::vector<uint8_t> gray(size_t(c.width) * c.height);
      for (size_t i = 0; i < gray.size(); ++i) gray[i] = uint8_t((299 * c.rgb[3 * i] + 587 * c.rgb[3 * i + 1] + 114 * c.rgb[3 * i + 2]) / 1000);
      views_->push_back(DetectBoard("pose " + std::to_string(k), gray.data(), c.width, c.height, {}));
    }
  }
  static void TearDownTestSuite() {
    delete views_;
    delete truth_;
  }
  static StationCalibration* truth_;
  static std::vector<BoardView>* views_;
};
StationCalibration* RenderedViews::truth_ = nullptr;
std::vector<BoardView>* RenderedViews::views_ = nullptr;

// Seven sharp VGA views with sub-pixel corners good to about 0.15 px (render_test) pin fx and fy
// to a few tenths of a percent; 1% (about 5 px) leaves room for the sensor noise and still fails
// a wrong pixel pitch, a swapped axis or a view ordering mix-up by far.
TEST_F(RenderedViews, ZhangRecoversTheTrueFocalLengthAndPrincipalPoint) {
  for (const auto& v : *views_) ASSERT_TRUE(v.found) << v.name << ": " << v.problem;
  auto r = CalibrateIntrinsics({}, *views_, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.converged()) << r->summary.BriefReport();
  const Intrinsics& k = r->intrinsics;
  EXPECT_NEAR(k.fx, truth_->rgb.fx, 0.01 * truth_->rgb.fx);
  EXPECT_NEAR(k.fy, truth_->rgb.fy, 0.01 * truth_->rgb.fy);
  // The principal point is the least well determined: within 8 px of the truth.
  EXPECT_NEAR(k.cx, truth_->rgb.cx, 8.0);
  EXPECT_NEAR(k.cy, truth_->rgb.cy, 8.0);
  EXPECT_LT(r->summary.rms_px, 0.5);
  EXPECT_EQ(r->summary.used, int(views_->size()));
  EXPECT_EQ(r->camera_from_board.size(), views_->size());
  EXPECT_GT(r->summary.time_s, 0);
}

TEST_F(RenderedViews, TooFewViewsIsAFailedSummaryNotAnError) {
  std::vector<BoardView> few(views_->begin(), views_->begin() + 3);
  few.push_back(few.back());
  few.back().name = "empty";
  few.back().found = false;
  few.back().corners.clear();
  auto r = CalibrateIntrinsics({}, few, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kFailed);
  EXPECT_NE(r->summary.message.find("only 3 usable board views of 4"), std::string::npos) << r->summary.message;
  EXPECT_NE(r->summary.message.find("empty: board not found"), std::string::npos) << r->summary.message;
}

TEST_F(RenderedViews, ViewsOfDifferentSizesAreAnError) {
  std::vector<BoardView> mixed = *views_;
  mixed[2].width = 1280;
  auto r = CalibrateIntrinsics({}, mixed, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
}

// Stereo against itself: the same views as left and right are the identity, with no baseline.
TEST_F(RenderedViews, StereoOfACameraWithItselfIsTheIdentity) {
  auto k = CalibrateIntrinsics({}, *views_, {});
  ASSERT_TRUE(k.ok() && k->summary.converged());
  auto s = CalibrateStereo({}, *views_, *views_, k->intrinsics, k->intrinsics, {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_TRUE(s->summary.converged()) << s->summary.BriefReport();
  EXPECT_LT(s->summary.baseline_m, 1e-6);
  EXPECT_LT(s->right_from_left.RotationAngleDeg(), 1e-4);
  EXPECT_EQ(s->summary.pairs, int(views_->size()));
  // With the intrinsics fixed one shared board is enough; none is a failure.
  auto one = CalibrateStereo({}, std::vector<BoardView>(views_->begin(), views_->begin() + 1), *views_, k->intrinsics, k->intrinsics, {});
  ASSERT_TRUE(one.ok());
  ASSERT_TRUE(one->summary.converged()) << one->summary.BriefReport();
  EXPECT_EQ(one->summary.pairs, 1);
  EXPECT_LT(one->summary.baseline_m, 1e-6);
  std::vector<BoardView> hidden = *views_;
  for (auto& v : hidden) v.found = false;
  auto none = CalibrateStereo({}, hidden, *views_, k->intrinsics, k->intrinsics, {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->summary.termination, Termination::kFailed);
  EXPECT_NE(none->summary.message.find("no board view seen by both cameras"), std::string::npos) << none->summary.message;
}

}  // namespace
}  // namespace hair::calib
