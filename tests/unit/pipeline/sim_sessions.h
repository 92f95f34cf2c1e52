// Test support for the pipeline tests: a small simulated hair session and a calibration session
// (the board in front of stations 1 and 2), written by common/sim into a temp folder in the store
// format, each rendered on first use; and helpers to damage copies of them.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "common/io/file_util.h"
#include "common/sim/sim_session.h"
#include "tests/support/test_data.h"

namespace hair::testing {

namespace fs = std::filesystem;

// Four stations at the rig's default poses; 200 strands, 2 depth frames and no DSLR still, so
// that a session takes a second or two to render.
class SimSessions {
 public:
  SimSessions() {
    auto rig = sim::MakeRig({});
    EXPECT_TRUE(rig.ok()) << rig.status().ToString();
    if (rig.ok()) rig_ = *rig;
    options_.out = tmp_.path() / "sim";
    options_.render.dslr = false;
    options_.render.depth_frames = 2;
    options_.wall_ns = 1'800'000'000'000'000'000;
  }
  const sim::SimRig& rig() const { return rig_; }
  // <tmp>/sim/sessions, where both sessions go.
  fs::path Root() const { return options_.out / "sessions"; }

  // The hair session's folder; empty, with a test failure, if it could not be written.
  const fs::path& Hair() {
    if (!hair_.empty()) return hair_;
    sim::Scene scene = sim::MakeStudio();
    auto head = sim::MakeHead({});
    EXPECT_TRUE(head.ok()) << head.status().ToString();
    if (!head.ok()) return hair_;
    scene.head = *head;
    sim::HairOptions ho;
    ho.num_strands = 200;
    auto hair = sim::GrowHair(*scene.head, ho);
    EXPECT_TRUE(hair.ok()) << hair.status().ToString();
    if (!hair.ok()) return hair_;
    scene.hair = *hair;
    sim::SimCaptureOptions o = options_;
    o.label = "hair";
    auto r = sim::WriteSimCapture(rig_, scene, o);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (r.ok()) hair_ = r->session_dir;
    return hair_;
  }

  // The calibration session's folder: the first board placement of the plan, for stations 1 and 2.
  const fs::path& Calibration() {
    if (!calibration_.empty()) return calibration_;
    sim::CalibrationPlanOptions po;
    po.poses_per_pair = 1;
    po.poses_per_station = 0;
    auto plan = sim::PlanCalibrationBoards(rig_, po);
    EXPECT_TRUE(plan.ok()) << plan.status().ToString();
    if (!plan.ok()) return calibration_;
    EXPECT_EQ((*plan)[0].stations, (std::vector<int>{1, 2}));
    sim::Scene scene = sim::MakeStudio();
    scene.board = (*plan)[0].board;
    sim::SimCaptureOptions o = options_;
    o.calibration = true;
    o.label = "calib";
    auto r = sim::WriteSimCapture(rig_, scene, o);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (r.ok()) calibration_ = r->session_dir;
    return calibration_;
  }

 private:
  ScopedTempDir tmp_{"hair-pipeline"};
  sim::SimRig rig_;
  sim::SimCaptureOptions options_;
  fs::path hair_, calibration_;
};

// A copy of a session under `into`, to damage without touching the original.
inline fs::path CopySession(const fs::path& session, const fs::path& into) {
  fs::create_directories(into);
  const fs::path copy = into / session.filename();
  fs::copy(session, copy, fs::copy_options::recursive);
  return copy;
}

// A test suite whose cases share one SimSessions, made before the first case and removed after
// the last; a failure to render a session fails the case that asked for it.
class SimSessionsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sessions_ = new SimSessions; }
  static void TearDownTestSuite() {
    delete sessions_;
    sessions_ = nullptr;
  }
  static fs::path Hair() { return sessions_->Hair(); }
  static fs::path Calibration() { return sessions_->Calibration(); }
  static inline SimSessions* sessions_ = nullptr;
};

// Replaces a file of a session with bytes that are no image.
inline void Corrupt(const fs::path& file) { ASSERT_TRUE(WriteFileAtomic(file, std::string("not an image at all")).ok()) << file; }

}  // namespace hair::testing
