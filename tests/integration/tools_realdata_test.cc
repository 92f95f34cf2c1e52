// hair-sim, hair-fuse and hair-calibrate on real data: the head mesh and the bunny (shipped in tests/data), the
// CT2Hair strands (../shared/data only) and OpenCV's stereo photos (Debian opencv-doc).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "tests/integration/run_tool.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;

TEST(ToolsRealData, RealStrandsOnTheRealHead) {
  auto hair = testing::TestDataFile("hair/Bangs_100.hair");
  auto head = testing::TestDataFile("head/generic_neutral_mesh.obj");
  if (hair.empty() || head.empty()) GTEST_SKIP() << testing::TestDataMissing(hair.empty() ? "hair/Bangs_100.hair" : "head/generic_neutral_mesh.obj");
  testing::ScopedTempDir tmp;
  auto sim = RunTool("server/tools/hair-sim", "--out " + tmp.path().string() + " --hair " + hair.string() + " --hair-scale 0.001 --head " +
                                                  head.string() + " --frames 2 --no-dslr --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  json j = json::parse(sim.out);
  // The 100 real strands are the guides of 200 children each (PlaceHairOptions::children_per_guide).
  EXPECT_EQ(j["strands"].get<int>(), 100 * 201);
  EXPECT_GT(j["points"].get<int>(), 1165 * 100);
  auto v = RunTool("server/tools/hair-session", "--json verify " + j["sessions"][0]["session"].get<std::string>());
  EXPECT_EQ(v.exit_code, 0) << v.out;
}

TEST(ToolsRealData, HairFuseFindsTheFaceOfTheRealHeadMesh) {
  auto head = testing::TestDataFile("head/generic_neutral_mesh.obj");
  if (head.empty()) GTEST_SKIP() << testing::TestDataMissing("head/generic_neutral_mesh.obj");
  testing::ScopedTempDir tmp;
  auto sim = RunTool("server/tools/hair-sim",
                     "--out " + tmp.path().string() + " --head " + head.string() + " --strands 1500 --no-dslr --no-contact-sheet --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  const std::string session = json::parse(sim.out)["sessions"][0]["session"].get<std::string>();
  auto r =
      RunTool("server/tools/hair-fuse", "--json session --session " + session + " --calibration " + (tmp.path() / "truth" / "rig.yaml").string() +
                                            " --out " + (tmp.path() / "fused").string() + " --background face --no-refine");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  json j = json::parse(r.out);
  EXPECT_EQ(j["background"], "face");
  ASSERT_TRUE(j["face"]["found"].get<bool>()) << j["face"]["message"];
  // A face's size where its depth puts it, and a face's relief (nose, eye sockets): the rules
  // that turn down the carpet in FaceBoxRealData pass the mesh's face by a wide margin.
  EXPECT_GT(j["face"]["width_m"].get<double>(), 0.12);
  EXPECT_LT(j["face"]["width_m"].get<double>(), 0.25);
  // (The eyeballs fill the sockets: about 9 mm, twice min_relief_m.)
  EXPECT_GT(j["face"]["relief_m"].get<double>(), 0.008);
  // The front camera is 1.2 m from the head centre; the face is nearer than that.
  EXPECT_GT(j["face"]["mean_depth_m"].get<double>(), 1.0);
  EXPECT_LT(j["face"]["mean_depth_m"].get<double>(), 1.2);
  std::cout << "face " << j["face"]["width_m"] << " m wide, relief " << j["face"]["relief_m"] << " m, at " << j["face"]["mean_depth_m"] << " m\n";
}

TEST(ToolsRealData, HairFuseAlignsTheBunnyFromTheIdentity) {
  auto b0 = testing::TestDataFile("bunny/bun0.pcd"), b4 = testing::TestDataFile("bunny/bun4.pcd");
  if (b0.empty() || b4.empty()) GTEST_SKIP() << testing::TestDataMissing(b0.empty() ? "bunny/bun0.pcd" : "bunny/bun4.pcd");
  auto r = RunTool("server/tools/hair-fuse", "--json align --source " + b0.string() + " --target " + b4.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  json j = json::parse(r.out);
  // The ground truth that maps bun0 into bun4's frame (row-major), from the data's README.
  const double truth[3][4] = {{0.825336, 0, -0.564642, 0.037267}, {0, 1, 0, 0}, {0.564642, 0, 0.825336, 0.038325}};
  // Rotation error from the trace of R_truth^T R, translation error from the last column.
  double trace = 0, dt2 = 0;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) trace += truth[k][i] * j["target_from_source"][k][i].get<double>();
    const double d = j["target_from_source"][i][3].get<double>() - truth[i][3];
    dt2 += d * d;
  }
  const double rot_deg = std::acos(std::min(1.0, (trace - 1) / 2)) * 180 / M_PI;
  // The target: within 1 deg and 2 mm (PCL's point-to-point ICP test stops about 6 deg short).
  EXPECT_LT(rot_deg, 1.0);
  EXPECT_LT(std::sqrt(dt2), 0.002);
  EXPECT_GT(j["fitness"].get<double>(), 0.8);
  EXPECT_EQ(j["source_points"].get<int>(), 397);
  // Without --init the global step ran first and produced the pose ICP refined.
  EXPECT_EQ(j["pose_from"], "global+icp") << r.out;
  ASSERT_TRUE(j["global"].is_object()) << r.out;
  EXPECT_EQ(j["global"]["termination"], "converged") << r.out;
  EXPECT_GT(j["global"]["inlier_share"].get<double>(), 0.5);
  // --no-global keeps the plain ICP from the identity, and says so.
  r = RunTool("server/tools/hair-fuse", "--json align --no-global --source " + b0.string() + " --target " + b4.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = json::parse(r.out);
  EXPECT_EQ(j["pose_from"], "icp from identity") << r.out;
  EXPECT_TRUE(j["global"].is_null()) << r.out;
  // --global with --init: the global step still runs.
  r = RunTool("server/tools/hair-fuse",
              "--json align --global --init '1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1' --source " + b0.string() + " --target " + b4.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(json::parse(r.out)["pose_from"], "global+icp") << r.out;
}

// hair-calibrate stereo on OpenCV's 13 real left/right chessboard pairs (Debian package
// opencv-doc; issue 16 item 1), as the issue ran it: it reported RMS 42.9 px and failed, where
// OpenCV's own stereo sample reaches an 83.6 mm baseline.
TEST(ToolsRealData, HairCalibrateStereoOnOpenCvsRealPairs) {
  const std::string dir = "/usr/share/doc/opencv-doc/examples/data";
  if (!std::filesystem::exists(dir + "/left01.jpg") || !std::filesystem::exists(dir + "/right14.jpg"))
    GTEST_SKIP() << "OpenCV's stereo pairs are not installed (" << dir
                 << "/left01.jpg ... right14.jpg): install the Debian package opencv-doc (deploy/install-deps.sh lists it)";
  auto r = RunTool("server/tools/hair-calibrate",
                   "--json stereo --left '" + dir + "/left*.jpg' --right '" + dir + "/right*.jpg' --board 9x6 --square 0.025");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  json j = json::parse(r.out);
  std::cout << "stereo: RMS " << j["rms_px"] << " px, baseline " << j["baseline_m"] << " m, " << j["pairs"] << " pairs, " << j["dropped_pairs"].size()
            << " dropped\n";
  EXPECT_LT(j["rms_px"].get<double>(), 1.0);
  EXPECT_NEAR(j["baseline_m"].get<double>(), 0.0836, 0.02 * 0.0836);
  EXPECT_EQ(j["pairs"].get<int>(), 13);  // left.jpg/right.jpg, a scene without a board, is the 14th file pair
  EXPECT_TRUE(j["dropped_pairs"].empty()) << j["dropped_pairs"].dump();
}

}  // namespace
}  // namespace hair
