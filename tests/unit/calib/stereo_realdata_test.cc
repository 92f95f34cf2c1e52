// Stereo on real photos (issue 16 item 1): OpenCV's 13 left/right chessboard pairs (Debian package
// opencv-doc; 9x6 inner corners, 25 mm squares, 640x480), through what `hair-calibrate stereo`
// runs: boards found in the files, each camera's intrinsics from its views, then the stereo with
// both fixed. OpenCV's own stereo sample reaches an 83.6 mm baseline on them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "server/calib/board_views.h"
#include "server/calib/intrinsics.h"
#include "server/pipeline/calibration_inputs.h"

namespace hair::calib {
namespace {

constexpr const char* kDir = "/usr/share/doc/opencv-doc/examples/data";

// left01..left14 and right01..right14 without 10, as `hair-calibrate stereo` pairs them (sorted).
std::vector<std::string> Files(const std::string& side) {
  std::vector<std::string> f;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%s%02d.jpg", side.c_str(), i);
    if (std::filesystem::exists(std::filesystem::path(kDir) / name)) f.push_back((std::filesystem::path(kDir) / name).string());
  }
  return f;
}

// The views and intrinsics, found once for the tests below.
struct Loaded {
  std::string missing;  // why the data is not there
  BoardSpec board;
  std::vector<BoardView> left, right;
  Intrinsics lk, rk;
  std::string error;
};

const Loaded& Load() {
  static const Loaded loaded = [] {
    Loaded d;
    const auto lf = Files("left"), rf = Files("right");
    if (lf.size() != 13 || rf.size() != 13) {
      d.missing = "OpenCV's stereo pairs are not installed (" + std::string(kDir) + "/left01.jpg ... right14.jpg, " + std::to_string(lf.size()) +
                  " and " + std::to_string(rf.size()) + " of 13 found): install the Debian package opencv-doc (deploy/install-deps.sh lists it)";
      return d;
    }
    d.board.cols = 9, d.board.rows = 6, d.board.square_m = 0.025;
    for (size_t i = 0; i < lf.size(); ++i) {
      d.left.push_back(pipeline::DetectBoardInFile(lf[i], d.board));
      d.right.push_back(pipeline::DetectBoardInFile(rf[i], d.board));
      d.left.back().name = d.right.back().name = "pair " + std::to_string(i + 1);
    }
    auto lk = CalibrateIntrinsics({}, d.left, d.board), rk = CalibrateIntrinsics({}, d.right, d.board);
    if (!lk.ok() || !lk->summary.converged() || !rk.ok() || !rk->summary.converged()) {
      d.error = "intrinsics: " + (lk.ok() ? lk->summary.message : lk.status().ToString()) + " / " +
                (rk.ok() ? rk->summary.message : rk.status().ToString());
      return d;
    }
    d.lk = lk->intrinsics, d.rk = rk->intrinsics;
    std::printf("intrinsics: left fx %.1f RMS %.3f px, right fx %.1f RMS %.3f px\n", d.lk.fx, lk->summary.rms_px, d.rk.fx, rk->summary.rms_px);
    return d;
  }();
  return loaded;
}

class OpenCvStereoPairs : public ::testing::Test {
 protected:
  void SetUp() override {
    const Loaded& d = Load();
    if (!d.missing.empty()) GTEST_SKIP() << d.missing;
    ASSERT_TRUE(d.error.empty()) << d.error;
    board_ = d.board, left_ = d.left, right_ = d.right, lk_ = d.lk, rk_ = d.rk;
  }
  BoardSpec board_;
  std::vector<BoardView> left_, right_;
  Intrinsics lk_, rk_;
};

TEST_F(OpenCvStereoPairs, CalibrateToOpenCvsBaselineWithSubPixelRms) {
  int by_colours = 0;
  for (const auto* side : {&left_, &right_})
    for (const auto& v : *side) {
      EXPECT_TRUE(v.found) << v.name << ": " << v.problem;
      by_colours += v.order_basis == CornerOrderBasis::kBoardColours;
    }
  EXPECT_EQ(by_colours, 26) << "the 9x6 board's colours should fix the corner order in every view";
  auto s = CalibrateStereo({}, left_, right_, lk_, rk_, board_);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_TRUE(s->summary.converged()) << s->summary.message;
  std::printf("stereo: RMS %.4f px (each camera alone %.4f px), baseline %.2f mm, rotation %.3f deg, %d pairs, %d dropped\n", s->summary.rms_px,
              s->summary.own_rms_px, s->summary.baseline_m * 1e3, s->right_from_left.RotationAngleDeg(), s->summary.pairs, s->summary.dropped_pairs);
  EXPECT_LT(s->summary.rms_px, 1.0);
  EXPECT_NEAR(s->summary.baseline_m, 0.0836, 0.02 * 0.0836);
  EXPECT_EQ(s->summary.pairs, 13);
  EXPECT_TRUE(s->dropped.empty());
}

// The order before issue 16 (the first corner nearer the image's top-left, whatever the
// colours): for boards held upside down in one camera against the other, the two views list
// their corners from opposite ends. The stereo drops those pairs, names them, and calibrates
// from the rest instead of failing the set.
TEST_F(OpenCvStereoPairs, TheOldImageOnlyOrderLosesPairsButNotTheSet) {
  auto old_order = [](std::vector<BoardView> views) {
    for (auto& v : views)
      if (v.corners.front().x() + v.corners.front().y() > v.corners.back().x() + v.corners.back().y())
        std::reverse(v.corners.begin(), v.corners.end());
    return views;
  };
  const std::vector<BoardView> l = old_order(left_), r = old_order(right_);
  int differ = 0;
  for (size_t i = 0; i < l.size(); ++i) differ += (l[i].corners.front() - left_[i].corners.front()).norm() > 1 ? 1 : 0;
  for (size_t i = 0; i < r.size(); ++i) differ += (r[i].corners.front() - right_[i].corners.front()).norm() > 1 ? 1 : 0;
  auto s = CalibrateStereo({}, l, r, lk_, rk_, board_);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  std::printf("old order (%d of 26 views listed from the other end): baseline %.2f mm, %s\n", differ, s->summary.baseline_m * 1e3,
              s->summary.message.c_str());
  for (const auto& d : s->dropped) std::printf("  dropped %s: %s\n", d.name.c_str(), d.dropped_because.c_str());
  ASSERT_TRUE(s->summary.converged()) << s->summary.message;
  EXPECT_LT(s->summary.rms_px, 1.0);
  EXPECT_NEAR(s->summary.baseline_m, 0.0836, 0.02 * 0.0836);
  EXPECT_EQ(s->summary.pairs + s->summary.dropped_pairs, 13);
}

}  // namespace
}  // namespace hair::calib
