// hair-fuse on simulated sessions, as real processes: station clouds, background removal, the
// refinement's decision, the merged cloud against the true surface, and bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/io/ply.h"
#include "tests/integration/run_tool.h"

namespace hair {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunTool;

// One simulated capture: hair-sim's output folder, its session and the session's truth.
struct SimCapture {
  fs::path out, session, truth, rig;
};

SimCapture Render(const fs::path& root, const std::string& style, int seed, const std::string& extra = "") {
  SimCapture c;
  c.out = root / (style + std::to_string(seed));
  auto r = RunTool("server/tools/hair-sim", "--out " + c.out.string() + " --style " + style + " --seed " + std::to_string(seed) +
                                                " --strands 3000 --scene wig --no-contact-sheet --json " + extra);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  if (r.exit_code != 0) return c;
  json j = json::parse(r.out);
  c.session = j["sessions"][0]["session"].get<std::string>();
  c.truth = c.out / "truth" / c.session.filename();
  c.rig = c.out / "truth" / "rig.yaml";
  return c;
}

json Fuse(const SimCapture& c, const fs::path& rig, const fs::path& out, const std::string& extra = "") {
  auto r = RunTool("server/tools/hair-fuse",
                   "--json session --session " + c.session.string() + " --calibration " + rig.string() + " --out " + out.string() + " " + extra);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  return r.exit_code == 0 ? json::parse(r.out) : json{};
}

json PoseError(const fs::path& estimate, const fs::path& truth) {
  auto r = RunTool("server/tools/hair-eval", "--json calibration --estimate " + estimate.string() + " --truth " + truth.string());
  EXPECT_EQ(r.exit_code, 0) << r.out;
  return json::parse(r.out);
}

json CloudError(const fs::path& cloud, const SimCapture& c, const fs::path& calibration) {
  auto r = RunTool("server/tools/hair-eval",
                   "--json cloud --cloud " + cloud.string() + " --truth " + c.truth.string() + " --calibration " + calibration.string());
  EXPECT_EQ(r.exit_code, 0) << r.out;
  return json::parse(r.out);
}

TEST(HairFuse, FusedCloudLiesOnTheTrueSurface) {
  testing::ScopedTempDir tmp("hair-fuse-test");
  // Two seeds and two styles, each with its DSLR stills, at the default Kinect noise.
  for (const SimCapture& c : {Render(tmp.path(), "wavy", 1), Render(tmp.path(), "curly", 2)}) {
    ASSERT_FALSE(c.session.empty());
    SCOPED_TRACE(c.session.filename().string());
    const fs::path out = c.out / "fused";
    json j = Fuse(c, c.rig, out);
    ASSERT_TRUE(j.value("ok", false));
    // The wig's head form has no face to find: the capture volume runs.
    EXPECT_EQ(j["background"], "volume");
    EXPECT_FALSE(j["face"]["found"].get<bool>());
    ASSERT_EQ(j["stations"].size(), 4u);
    for (const auto& st : j["stations"]) {
      const auto& steps = st["steps"];
      ASSERT_EQ(steps.size(), 5u);
      EXPECT_EQ(steps[0]["step"], "valid depth readings");
      EXPECT_EQ(steps[1]["step"], "capture volume");
      EXPECT_EQ(steps[2]["step"], "flying pixels");
      EXPECT_EQ(steps[4]["step"], "statistical outliers");
      // Many readings of a 640x480 frame, most of them the studio the volume removes (its far walls
      // lie beyond the Kinect's 4 m and read nothing).
      EXPECT_GT(steps[0]["kept"].get<int>(), 30000);
      EXPECT_LT(steps[1]["kept"].get<int>(), 40000);
      EXPECT_GT(steps[1]["kept"].get<int>(), 10000);
      for (size_t k = 1; k < steps.size(); ++k)
        EXPECT_EQ(steps[k]["kept"].get<int>() + steps[k]["removed"].get<int>(), steps[k - 1]["kept"].get<int>()) << steps[k]["step"];
      EXPECT_GT(steps[2]["removed"].get<int>(), 0);
      EXPECT_EQ(st["points"], steps[4]["kept"]);
      // The DSLR colours most points; a few are hidden behind hair it sees in front of them.
      EXPECT_GT(st["dslr"]["seen"].get<double>(), 0.9 * st["points"].get<double>());
      EXPECT_GT(st["dslr"]["hidden"].get<int>(), 0);
    }
    // From the true calibration the refinement must not make things worse: either the decision
    // keeps the calibration, or the refined poses stay within the 0.3 deg and 3 mm.
    json pe = PoseError(out / "rig-fused.yaml", c.rig);
    EXPECT_LT(pe["max_rotation_error_deg"].get<double>(), 0.3) << j["decision"];
    EXPECT_LT(pe["max_translation_error_mm"].get<double>(), 3.0) << j["decision"];
    // The merged cloud: the target is RMS <= 3 mm to the true head and hair.
    json ce = CloudError(out / "fused.ply", c, out / "rig-fused.yaml");
    EXPECT_LT(ce["rms_mm"].get<double>(), 3.0);
    EXPECT_GT(ce["points"].get<int>(), 40000);
    std::cout << c.session.filename().string() << ": " << j["decision"].get<std::string>() << "; cloud RMS " << ce["rms_mm"] << " mm, p95 "
              << ce["p95_mm"] << " mm over " << ce["points"] << " points; " << j["total_s"] << " s\n";
    // Binary PLY with colour and normals, and one cloud per station.
    auto ply = ReadPly(out / "fused.ply");
    ASSERT_TRUE(ply.ok()) << ply.status().ToString();
    EXPECT_EQ(ply->cloud.size(), j["fused_points"].get<size_t>());
    EXPECT_EQ(ply->cloud.colors.size(), ply->cloud.size());
    EXPECT_EQ(ply->cloud.normals.size(), ply->cloud.size());
    std::ifstream f(out / "fused.ply");
    std::string head((std::istreambuf_iterator<char>(f)), {});
    EXPECT_NE(head.substr(0, 200).find("format binary_little_endian"), std::string::npos);
    for (int s = 1; s <= 4; ++s) EXPECT_TRUE(fs::exists(out / ("station-" + std::to_string(s) + ".ply")));
  }
}

TEST(HairFuse, RefinementFromAPerturbedCalibrationIsReported) {
  testing::ScopedTempDir tmp("hair-fuse-test");
  const SimCapture c = Render(tmp.path(), "wavy", 1, "--no-dslr");
  ASSERT_FALSE(c.session.empty());
  const fs::path perturbed = c.out / "perturbed.yaml";
  auto p = RunTool("server/tools/hair-eval",
                   "--json perturb-rig --rig " + c.rig.string() + " --out " + perturbed.string() + " --rotation-deg 1 --translation-mm 10 --seed 1");
  ASSERT_EQ(p.exit_code, 0) << p.out;
  json start = PoseError(perturbed, c.rig);
  EXPECT_NEAR(start["max_rotation_error_deg"].get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(start["max_translation_error_mm"].get<double>(), 10.0, 0.5);
  json j = Fuse(c, perturbed, c.out / "fused-perturbed");
  ASSERT_TRUE(j.value("ok", false));
  ASSERT_EQ(j["pairs"].size(), 4u);  // 1-2, 2-3, 3-4 and the closing 4-1
  // The decision follows the overlap scores it names, and a move larger than a refinement may
  // correct (10 deg, or 50 mm RMS of a station's points, by default) is refused.
  const double before = j["fitness_before"], after = j["fitness_after"];
  json end = PoseError(c.out / "fused-perturbed" / "rig-fused.yaml", c.rig);
  if (j["refined"].get<bool>()) {
    EXPECT_LE(j["max_correction_deg"].get<double>(), 10.0);
    EXPECT_LE(j["max_correction_mm"].get<double>(), 50.0);
    EXPECT_TRUE(after > before + 1e-3 || (after >= before - 1e-3 && j["rmse_after_mm"] < j["rmse_before_mm"])) << j["decision"];
  } else {
    EXPECT_NE(j["decision"].get<std::string>().find("calibration kept"), std::string::npos);
  }
  // Refined or not, the clouds end no farther from the true surface than the stale
  // calibration leaves them, and a refinement brings them markedly closer.
  json stale = Fuse(c, perturbed, c.out / "fused-stale", "--no-refine");
  ASSERT_TRUE(stale.value("ok", false));
  const double rms_stale = CloudError(c.out / "fused-stale" / "fused.ply", c, c.out / "fused-stale" / "rig-fused.yaml")["rms_mm"];
  const double rms_end = CloudError(c.out / "fused-perturbed" / "fused.ply", c, c.out / "fused-perturbed" / "rig-fused.yaml")["rms_mm"];
  if (j["refined"].get<bool>()) {
    EXPECT_LT(rms_end, 0.75 * rms_stale) << j["decision"];
  } else {
    EXPECT_DOUBLE_EQ(rms_end, rms_stale) << j["decision"];
  }
  // The same poses scored along the directions the data determines (fusion.json's weakest
  // direction of each station taken out): every station but the reference, a determined one whole.
  const fs::path fusion_json = c.out / "fused-perturbed" / "fusion.json";
  auto d = RunTool("server/tools/hair-eval", "--json calibration --estimate " + (c.out / "fused-perturbed" / "rig-fused.yaml").string() +
                                                 " --truth " + c.rig.string() + " --fusion " + fusion_json.string());
  ASSERT_EQ(d.exit_code, 0) << d.out;
  const json dp = json::parse(d.out)["determined_part"];
  ASSERT_EQ(dp["stations"].size(), 3u) << dp;
  for (const auto& st : dp["stations"]) {
    EXPECT_TRUE(st["observability"].get<bool>()) << st;
    EXPECT_GE(st["determined_rotation_error_deg"].get<double>(), 0) << st;
    if (st["determined"].get<bool>()) {
      EXPECT_DOUBLE_EQ(st["determined_rotation_error_deg"].get<double>(), st["rotation_error_deg"].get<double>());
    }
  }
  std::cout << "along the determined directions: at most " << dp["max_rotation_error_deg"] << " deg, " << dp["max_translation_error_mm"] << " mm\n";
  {
    std::ofstream bad(c.out / "not-fusion.json");
    bad << "[1, 2]";
  }
  auto bad = RunTool("server/tools/hair-eval", "--json calibration --estimate " + perturbed.string() + " --truth " + c.rig.string() + " --fusion " +
                                                   (c.out / "not-fusion.json").string());
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_NE(bad.out.find("not a fusion.json"), std::string::npos) << bad.out;
  std::cout << "from 1 deg / 10 mm: " << j["decision"].get<std::string>() << "; cloud RMS " << rms_stale << " -> " << rms_end << " mm; poses now "
            << end["max_rotation_error_deg"] << " deg, " << end["max_translation_error_mm"]
            << " mm from the truth (the issue's 0.3 deg / 3 mm is not met)\n";
  // Misaligned clouds overlap less: the calibrated start scores lower than the true one does.
  json good = Fuse(c, c.rig, c.out / "fused-true");
  EXPECT_LT(before, good["fitness_before"].get<double>());
}

TEST(HairFuse, BadInputIsNamed) {
  testing::ScopedTempDir root("hair-fuse-test");
  const SimCapture c = Render(root.path(), "straight", 3, "--no-dslr --frames 2");
  ASSERT_FALSE(c.session.empty());
  // A rig file that is not there.
  auto r = RunTool("server/tools/hair-fuse", "--json session --session " + c.session.string() + " --calibration /nonexistent.yaml --out /tmp/x");
  EXPECT_NE(r.exit_code, 0);
  // A corrupted depth image names the file and nothing is written.
  testing::ScopedTempDir tmp;
  const fs::path copy = tmp.path() / "session";
  fs::copy(c.session, copy, fs::copy_options::recursive);
  {
    std::ofstream f(copy / "station-2" / "depth.png", std::ios::binary | std::ios::trunc);
    f << "not a png";
  }
  r = RunTool("server/tools/hair-fuse",
              "--json session --session " + copy.string() + " --calibration " + c.rig.string() + " --out " + (tmp.path() / "out").string());
  EXPECT_EQ(r.exit_code, 1);
  json j = json::parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_NE(j["error"].get<std::string>().find("station-2/depth.png"), std::string::npos) << j["error"];
  EXPECT_FALSE(fs::exists(tmp.path() / "out" / "fused.ply"));
  // A calibration session is not a hair session.
  testing::ScopedTempDir cal;
  auto sim = RunTool("server/tools/hair-sim", "--out " + cal.path().string() +
                                                  " --calibration --pair-poses 0 --intrinsic-poses 1 --stations 1 "
                                                  "--no-dslr --no-contact-sheet --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  const std::string cal_session = json::parse(sim.out)["sessions"][0]["session"];
  r = RunTool("server/tools/hair-fuse",
              "--json session --session " + cal_session + " --calibration " + c.rig.string() + " --out " + (tmp.path() / "out2").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(json::parse(r.out)["error"].get<std::string>().find("calibration session"), std::string::npos) << r.out;
  // align: a file that is not a cloud, and an --init that is not a rotation.
  r = RunTool("server/tools/hair-fuse",
              "--json align --source " + (copy / "manifest.json").string() + " --target " + (copy / "manifest.json").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(json::parse(r.out)["error"].get<std::string>().find("expected .pcd or .ply"), std::string::npos) << r.out;
  const fs::path st1 = tmp.path() / "two.ply";
  PointCloud two;
  two.points = {{0, 0, 1}, {0.1f, 0, 1}};
  ASSERT_TRUE(WritePly(st1, two).ok());
  r = RunTool("server/tools/hair-fuse",
              "--json align --source " + st1.string() + " --target " + st1.string() + " --init '2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(json::parse(r.out)["error"].get<std::string>().find("not a rotation"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace hair
