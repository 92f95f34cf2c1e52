// The batch controller's pure parts: the stage cache key and entries, and the JSON progress lines
// hair-server's job runner reads.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/io/file_util.h"
#include "server/pipeline/reconstruct.h"
#include "server/pipeline/reconstruct_events.h"
#include "server/pipeline/reconstruct_stages.h"
#include "server/pipeline/stage_cache.h"
#include "tests/support/test_data.h"

namespace hair::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(ReconstructOptions, DefaultsAreValidOnceThePathsAreGiven) {
  ReconstructOptions o;
  EXPECT_FALSE(o.Validate().ok());  // no session, calibration or folder
  o.session = "s";
  o.calibration = "rig.yaml";
  o.out_dir = "out";
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().message();
  o.quality = "draft";
  EXPECT_NE(o.Validate().message().find("'preview' or 'full'"), std::string::npos);
  o.quality = "full";
  o.render_width_px = 8;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(ReconstructOptions, StagesFollowTheOptions) {
  ReconstructOptions o;
  const std::vector<std::string> names = ReconstructStageNames(o);
  ASSERT_GE(names.size(), 2u);
  EXPECT_EQ(names[0], "fuse");
  EXPECT_EQ(names[1], "strands");
  // Every stage name is distinct: each has its own cache entry.
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
}

TEST(StageCacheKey, SameInputsGiveTheSameKeyAndAnyChangeAnother) {
  const json inputs = {{"manifest_sha256", "ab12"}, {"calibration_sha256", "cd34"}};
  const json options = {{"segmentation", "default"}, {"voxel_m", 0.002}};
  const std::string key = StageCacheKey("strands", "up", inputs, options);
  EXPECT_EQ(key.size(), 64u);  // sha256 in hex
  EXPECT_EQ(key, StageCacheKey("strands", "up", inputs, options));
  // The order fields are given in does not matter (canonical JSON).
  const json reordered = {{"voxel_m", 0.002}, {"segmentation", "default"}};
  EXPECT_EQ(key, StageCacheKey("strands", "up", inputs, reordered));
  // The stage, the upstream key, an input and an option each change it.
  EXPECT_NE(key, StageCacheKey("export", "up", inputs, options));
  EXPECT_NE(key, StageCacheKey("strands", "up2", inputs, options));
  json other_inputs = inputs;
  other_inputs["manifest_sha256"] = "ab13";
  EXPECT_NE(key, StageCacheKey("strands", "up", other_inputs, options));
  json other_options = options;
  other_options["segmentation"] = "thesis";
  EXPECT_NE(key, StageCacheKey("strands", "up", inputs, other_options));
  other_options = options;
  other_options["voxel_m"] = 0.0021;
  EXPECT_NE(key, StageCacheKey("strands", "up", inputs, other_options));
}

TEST(StageCacheKey, TheStageTablesKeyCoversTheStrandOptions) {
  ReconstructOptions a, b;
  b.strands.segmentation = SegmentationMethod::kThesis;
  const auto sa = ReconstructStages(a), sb = ReconstructStages(b);
  EXPECT_EQ(sa[0].options, sb[0].options);  // fuse: the same
  EXPECT_NE(sa[1].options, sb[1].options);  // strands: not
  b = a;
  b.fusion.voxel_m = 0.003;
  EXPECT_NE(ReconstructStages(a)[0].options, ReconstructStages(b)[0].options);
}

TEST(StageCache, EntryRoundTripsAndAnAlteredOutputIsSeen) {
  testing::ScopedTempDir tmp("stage-cache-test");
  const fs::path dir = tmp.path();
  ASSERT_TRUE(WriteFileAtomic(dir / "a.txt", std::string("hello")).ok());
  StageCacheEntry e;
  e.stage = "fuse";
  e.key = StageCacheKey("fuse", "", json::object(), json::object());
  e.outputs.push_back({"a.txt", *Sha256File(dir / "a.txt"), 5});
  e.summary = {{"points", 12}};
  e.termination = "converged";
  e.time_s = 1.5;
  ASSERT_TRUE(WriteStageCache(dir, e).ok());
  auto back = ReadStageCache(dir, "fuse");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->key, e.key);
  ASSERT_EQ(back->outputs.size(), 1u);
  EXPECT_EQ(back->summary["points"], 12);
  EXPECT_EQ(CheckCachedOutputs(dir, *back), "");
  // Same size, one byte different: the sha256 tells.
  ASSERT_TRUE(WriteFileAtomic(dir / "a.txt", std::string("hellp")).ok());
  EXPECT_NE(CheckCachedOutputs(dir, *back).find("sha256"), std::string::npos);
  fs::remove(dir / "a.txt");
  EXPECT_NE(CheckCachedOutputs(dir, *back).find("missing"), std::string::npos);
  // No entry, and a damaged one.
  EXPECT_EQ(ReadStageCache(dir, "strands").status().code(), StatusCode::kNotFound);
  std::ofstream(StageCachePath(dir, "strands")) << "{not json";
  EXPECT_EQ(ReadStageCache(dir, "strands").status().code(), StatusCode::kDataLoss);
}

TEST(ReconstructEvents, LinesHaveTheDocumentedForm) {
  ReconstructEvent s;
  s.kind = ReconstructEventKind::kStage;
  s.stage = "fuse";
  s.index = 1;
  s.count = 6;
  s.state = "running";
  EXPECT_EQ(ReconstructEventLine(s), R"({"event":"stage","stage":"fuse","index":1,"count":6,"state":"running"})");
  s.state = "done";
  s.time_s = 1.25;
  EXPECT_EQ(ReconstructEventLine(s), R"({"event":"stage","stage":"fuse","index":1,"count":6,"state":"done","time_s":1.25})");
  ReconstructEvent p;
  p.kind = ReconstructEventKind::kProgress;
  p.stage = "strands";
  p.fraction = 0.5;
  p.overall = 0.25;
  p.step = "view 2 of 4";
  EXPECT_EQ(ReconstructEventLine(p), R"({"event":"progress","stage":"strands","fraction":0.5,"overall":0.25,"step":"view 2 of 4"})");
  ReconstructEvent d;
  d.kind = ReconstructEventKind::kDone;
  d.out = "/r";
  d.summary = "/r/summary.json";
  d.reused = {"fuse"};
  d.time_s = 2;
  EXPECT_EQ(ReconstructEventLine(d), R"({"event":"done","out":"/r","summary":"/r/summary.json","reused":["fuse"],"time_s":2.0})");
  ReconstructEvent x;
  x.kind = ReconstructEventKind::kError;
  x.stage = "strands";
  x.message = "a \"quoted\" word\nand a line";
  EXPECT_EQ(ReconstructEventLine(x), R"({"event":"error","stage":"strands","message":"a \"quoted\" word\nand a line"})");
  ReconstructEvent c;
  c.kind = ReconstructEventKind::kCancelled;
  c.stage = "render";
  EXPECT_EQ(ReconstructEventLine(c), R"({"event":"cancelled","stage":"render"})");
  // One line each: nothing in them breaks the line.
  for (const auto& e : {s, p, d, x, c}) EXPECT_EQ(ReconstructEventLine(e).find('\n'), std::string::npos);
}

TEST(ReconstructEvents, LinesParseBack) {
  ReconstructEvent p;
  p.kind = ReconstructEventKind::kProgress;
  p.stage = "render";
  p.fraction = 0.75;
  p.overall = 0.9;
  p.step = "station 3 of 4";
  auto back = ParseReconstructEventLine(ReconstructEventLine(p));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->kind, ReconstructEventKind::kProgress);
  EXPECT_EQ(back->stage, "render");
  EXPECT_DOUBLE_EQ(back->fraction, 0.75);
  EXPECT_EQ(back->step, "station 3 of 4");
  ReconstructEvent d;
  d.kind = ReconstructEventKind::kDone;
  d.out = "/r";
  d.summary = "/r/summary.json";
  d.reused = {"fuse", "strands"};
  back = ParseReconstructEventLine(ReconstructEventLine(d));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->reused, d.reused);
  for (const char* bad : {"", "not json", R"({"event":"nope","stage":"x"})", R"({"event":"stage","stage":"fuse"})",
                          R"({"event":"stage","stage":"fuse","index":1,"count":2,"state":"sleeping"})", R"({"event":"error","message":"m"})"})
    EXPECT_FALSE(ParseReconstructEventLine(bad).ok()) << bad;
}

TEST(ReconstructErrors, TheStageIsReadFromTheMessage) {
  EXPECT_EQ(ErrorStage(FailedPrecondition("stage strands: station 2: no dslr.jpg")), "strands");
  EXPECT_EQ(ErrorStage(Cancelled("stage render: cancelled")), "render");
  EXPECT_EQ(ErrorStage(InvalidArgument("something else")), "validate");
}

}  // namespace
}  // namespace hair::pipeline
