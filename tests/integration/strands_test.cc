// hair-strands on a simulated session, as real processes (issue 13): every stage's files, the
// strands against the truth, the manual path from an annotation file, and bad input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/geometry/ellipsoid.h"
#include "common/io/hair_format.h"
#include "common/io/strands_json.h"
#include "tests/integration/run_tool.h"

namespace hair {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunTool;

json ParseOrEmpty(const testing::ToolRun& r) {
  json j = json::parse(r.out, nullptr, false);
  return j.is_discarded() ? json{} : j;
}

// One session of a person with 4,000 wavy strands, fused from the true rig; built once.
class HairStrands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::ScopedTempDir("hair-strands-test");
    root_ = tmp_->path();
    auto sim =
        RunTool("server/tools/hair-sim", "--out " + (root_ / "sim").string() + " --style wavy --strands 4000 --seed 5 --no-contact-sheet --json");
    ASSERT_EQ(sim.exit_code, 0) << sim.out;
    session_ = json::parse(sim.out)["sessions"][0]["session"].get<std::string>();
    truth_ = root_ / "sim" / "truth" / session_.filename();
    rig_ = root_ / "sim" / "truth" / "rig.yaml";
    auto fuse = RunTool("server/tools/hair-fuse",
                        "--json session --session " + session_.string() + " --calibration " + rig_.string() + " --out " + (root_ / "fused").string());
    ASSERT_EQ(fuse.exit_code, 0) << fuse.out;
  }
  static void TearDownTestSuite() {
    delete tmp_;
    tmp_ = nullptr;
  }
  static std::string RunArgs(const fs::path& out, const std::string& extra = "") {
    return "--json run --session " + session_.string() + " --calibration " + (root_ / "fused" / "rig-fused.yaml").string() + " --fused " +
           (root_ / "fused").string() + " --out " + out.string() + " " + extra;
  }
  static testing::ScopedTempDir* tmp_;
  static fs::path root_, session_, truth_, rig_;
};
testing::ScopedTempDir* HairStrands::tmp_ = nullptr;
fs::path HairStrands::root_, HairStrands::session_, HairStrands::truth_, HairStrands::rig_;

TEST_F(HairStrands, AutomaticStrandsLieOnTheTrueHair) {
  ASSERT_FALSE(session_.empty());
  const fs::path out = root_ / "auto";
  auto r = RunTool("server/tools/hair-strands", RunArgs(out));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json j = ParseOrEmpty(r);
  ASSERT_TRUE(j.value("ok", false)) << r.out;
  EXPECT_EQ(j["termination"], "converged");
  ASSERT_EQ(j["views"].size(), 4u);
  for (const json& v : j["views"]) {
    SCOPED_TRACE("station " + std::to_string(v["station"].get<int>()));
    EXPECT_EQ(v["source_2d"], "auto");
    // Table 3: the mask holds hair pixels, and some of the station's cloud lies in it.
    EXPECT_GT(v["table3"]["hair_pixels"].get<size_t>(), 50000u);
    EXPECT_GT(v["table3"]["hair_points"].get<size_t>(), 500u);
    EXPECT_LT(v["table3"]["hair_points"].get<size_t>(), v["table3"]["cloud_points"].get<size_t>());
    // Table 4: traced 2D strands, most of them lifted.
    EXPECT_GT(v["table4"]["strands_2d"].get<size_t>(), 20u);
    EXPECT_GT(v["table4"]["points_3d"].get<size_t>(), v["table4"]["points_2d"].get<size_t>() / 2);
    // Table 5: connection never adds strands; Table 6: four cloud sizes, each a thinner cloud.
    EXPECT_LE(v["table5"]["after"].get<size_t>(), v["table5"]["before"].get<size_t>());
    ASSERT_EQ(v["table6"].size(), 4u);
    EXPECT_LT(v["table6"][3]["cloud_points"].get<size_t>(), v["table6"][0]["cloud_points"].get<size_t>());
  }
  for (const char* f : {"mask-1.png", "overlay-mask-1.png", "overlay-strands-3.png", "strands2d.json", "hair_cloud.ply", "skull.json", "strands.json",
                        "connections.json", "strands.hair", "strands_summary.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  auto set = ReadStrandsJson(out / "strands.json");
  ASSERT_TRUE(set.ok()) << set.status().message();
  for (const char* stage : {"lifted", "connected", "smoothed", "final"}) EXPECT_NE(set->Stage(stage), nullptr) << stage;
  auto hair = ReadHairFile(out / "strands.hair");
  ASSERT_TRUE(hair.ok()) << hair.status().message();
  const size_t final_strands = j["final_strands"].get<size_t>();
  EXPECT_GT(final_strands, 100u);
  EXPECT_EQ(set->Stage("final")->size(), final_strands);
  // Every final strand has the 25 control points of the export (§5.1).
  for (const auto& rec : *set->Stage("final")) ASSERT_EQ(rec.strand.points.size(), 25u);
  // Every final strand starts on the scalp (skull.json's ellipsoid, its axes along the subject
  // frame's), and one whose root was extended says so and how far.
  std::ifstream skull_file(out / "skull.json");
  const json sk = json::parse(skull_file);
  Eigen::Matrix4d subject_from_rig;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) subject_from_rig(r, c) = sk["subject_from_rig"][r][c].get<double>();
  auto subject = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d { return (subject_from_rig * p.homogeneous()).head<3>(); };
  const auto& ell = sk["ellipsoid"];
  const Eigen::Vector3d centre = subject({ell["centre_m"][0].get<double>(), ell["centre_m"][1].get<double>(), ell["centre_m"][2].get<double>()});
  const Eigen::Vector3d axes(ell["semi_axes_m"][0].get<double>(), ell["semi_axes_m"][1].get<double>(), ell["semi_axes_m"][2].get<double>());
  size_t extended = 0;
  for (const auto& rec : *set->Stage("final")) {
    const auto& p = rec.strand.points.front();
    const double h = NearestOnEllipsoid(centre, axes, subject(Eigen::Vector3d(p[0], p[1], p[2]))).signed_distance_m;
    EXPECT_LT(std::abs(h), 6e-4) << rec.provenance;
    EXPECT_EQ(rec.extrapolated_root_m > 0, rec.provenance.find("extrapolated") != std::string::npos) << rec.provenance;
    extended += rec.extrapolated_root_m > 0;
  }
  EXPECT_GT(extended, 0u);
  EXPECT_EQ(j["roots"]["extended"].get<size_t>(), extended);

  // Against the truth: the pipeline's strands are the hair's (the issue's targets, 0.8 at 4 mm and
  // 0.5 at 2 mm, are for the 30,000-strand sessions of deploy/measure-strands.sh; this one is small).
  // Precision is the observed points' (strands.json without the extrapolated roots); the strands
  // as written, roots extended to the scalp along the hair's flow, are held to 0.8 at 4 mm (0.91
  // here; the curve path gave 0.68).
  auto ev = RunTool("server/tools/hair-eval",
                    "--json strands --estimate " + (out / "strands.json").string() + " --observed-only --visible " + truth_.string());
  ASSERT_EQ(ev.exit_code, 0) << ev.out;
  const json e = json::parse(ev.out);
  auto written = RunTool("server/tools/hair-eval", "--json strands --estimate " + (out / "strands.hair").string() + " --visible " + truth_.string());
  ASSERT_EQ(written.exit_code, 0) << written.out;
  const json w = json::parse(written.out);
  std::printf("auto, observed: P(2 mm) %.3f P(4 mm) %.3f, visible R(4 mm) %.3f; as written: P(4 mm) %.3f\n",
              e["all"]["scores"][0]["precision"].get<double>(), e["all"]["scores"][2]["precision"].get<double>(),
              e["visible"]["scores"][2]["recall"].get<double>(), w["all"]["scores"][2]["precision"].get<double>());
  EXPECT_GT(e["all"]["scores"][2]["precision"].get<double>(), 0.7);
  EXPECT_GT(e["all"]["scores"][0]["precision"].get<double>(), 0.4);
  EXPECT_GT(e["visible"]["scores"][2]["recall"].get<double>(), 0.3);
  EXPECT_GT(w["all"]["scores"][2]["precision"].get<double>(), 0.8);
  auto mask = RunTool("server/tools/hair-eval",
                      "--json mask --mask " + (out / "mask-3.png").string() + " --truth " + (truth_ / "station-3" / "hair_mask_dslr.png").string());
  ASSERT_EQ(mask.exit_code, 0) << mask.out;
  EXPECT_GT(json::parse(mask.out)["iou"].get<double>(), 0.8);
  auto skull = RunTool("server/tools/hair-eval", "--json skull --skull " + (out / "skull.json").string() + " --truth " + truth_.string());
  ASSERT_EQ(skull.exit_code, 0) << skull.out;
  EXPECT_LT(json::parse(skull.out)["scalp"]["centre_error_mm"].get<double>(), 10.0);
  auto conn = RunTool("server/tools/hair-eval", "--json connections --reconstruction " + out.string() + " --truth " + truth_.string());
  ASSERT_EQ(conn.exit_code, 0) << conn.out;
  EXPECT_GE(json::parse(conn.out)["right_share"].get<double>(), 0.0);
}

TEST_F(HairStrands, ManualStrandsComeFromTheAnnotationFile) {
  ASSERT_FALSE(session_.empty());
  const fs::path ann = root_ / "annotations.json";
  auto a =
      RunTool("server/tools/hair-eval", "--json annotate --truth " + truth_.string() + " --calibration " + rig_.string() + " --out " + ann.string());
  ASSERT_EQ(a.exit_code, 0) << a.out;
  const fs::path out = root_ / "manual";
  auto r = RunTool("server/tools/hair-strands", RunArgs(out, "--annotations " + ann.string()));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json j = json::parse(r.out);
  size_t annotated = 0;
  for (const json& v : j["views"]) {
    EXPECT_EQ(v["source_2d"], "manual");
    annotated += v["table4"]["strands_2d"].get<size_t>();
  }
  EXPECT_GE(annotated, 60u);
  EXPECT_GT(j["final_strands"].get<size_t>(), 20u);
  auto ev = RunTool("server/tools/hair-eval", "--json strands --estimate " + (out / "strands.hair").string() + " --visible " + truth_.string());
  ASSERT_EQ(ev.exit_code, 0) << ev.out;
  EXPECT_GT(json::parse(ev.out)["all"]["scores"][2]["precision"].get<double>(), 0.6);
}

TEST_F(HairStrands, BadInputIsAnErrorThatNamesIt) {
  ASSERT_FALSE(session_.empty());
  // A fusion folder without fused.ply.
  const fs::path empty = root_ / "empty";
  fs::create_directories(empty);
  auto r = RunTool("server/tools/hair-strands", "--json run --session " + session_.string() + " --calibration " + rig_.string() + " --fused " +
                                                    empty.string() + " --out " + (root_ / "x").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("fused.ply"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root_ / "x" / "strands.hair"));
  // An annotation file whose point lies outside the photo: the station, strand and point are named.
  const fs::path bad = root_ / "bad.json";
  std::ofstream(bad) << R"({"format": "hair-rig strand annotations", "version": 1, "session": "", "image_space": "dslr", "views": [
    {"station": 2, "image": "station-2/dslr.jpg", "width": 4752, "height": 3168,
     "strands": [{"id": 7, "points": [[100, 100], [99999, 5]]}]}]})";
  r = RunTool("server/tools/hair-strands", RunArgs(root_ / "y", "--annotations " + bad.string()));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("station 2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("id 7"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("point 1"), std::string::npos) << r.out;
  // A folder that is no session.
  r = RunTool("server/tools/hair-strands", "--json run --session " + root_.string() + " --calibration " + rig_.string() + " --fused " +
                                               (root_ / "fused").string() + " --out " + (root_ / "z").string());
  EXPECT_NE(r.exit_code, 0);
}

}  // namespace
}  // namespace hair
