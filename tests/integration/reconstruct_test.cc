// hair-reconstruct end to end, as a real process (issue 14 items 1 and 8): every stage on a small
// simulated session, the outputs of DESIGN §5 and summary.json, a rerun that reuses every stage,
// a changed strand option that reruns from the strand stage on, cancelling, and bad input that
// fails naming the stage and leaves no folder.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "server/pipeline/reconstruct_events.h"
#include "tests/integration/run_tool.h"

namespace hair {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using pipeline::ReconstructEvent;
using pipeline::ReconstructEventKind;
using testing::RunTool;

// Every line of a --json run, parsed; a line that is not the protocol fails the test.
std::vector<ReconstructEvent> Events(const std::string& out) {
  std::vector<ReconstructEvent> events;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    auto e = pipeline::ParseReconstructEventLine(line);
    EXPECT_TRUE(e.ok()) << e.status().message();
    if (e.ok()) events.push_back(*e);
  }
  return events;
}

json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  json j = json::parse(in, nullptr, false);
  return j.is_discarded() ? json{} : j;
}

bool HaveBlender() { return std::system("blender --version > /dev/null 2>&1") == 0; }

// One 2,000-strand session and a calibration session, simulated once; the first full run of
// hair-reconstruct on it, at preview with a 160 px, 4-sample render (or --no-render without Blender).
class Reconstruct : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::ScopedTempDir("hair-reconstruct-test");
    root_ = tmp_->path();
    auto sim =
        RunTool("server/tools/hair-sim", "--out " + (root_ / "sim").string() + " --style wavy --strands 2000 --seed 9 --no-contact-sheet --json");
    ASSERT_EQ(sim.exit_code, 0) << sim.out;
    session_ = json::parse(sim.out)["sessions"][0]["session"].get<std::string>();
    truth_ = root_ / "sim" / "truth" / session_.filename();
    rig_ = root_ / "sim" / "truth" / "rig.yaml";
    blender_ = HaveBlender();
    first_ = RunTool("server/tools/hair-reconstruct", Args(root_ / "recon"));
  }
  static void TearDownTestSuite() {
    delete tmp_;
    tmp_ = nullptr;
  }
  static std::string Args(const fs::path& out, const std::string& extra = "") {
    return session_.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --quality preview --truth " + truth_.string() +
           (blender_ ? " --render-width 160 --samples 4" : " --no-render") + " " + extra;
  }
  // A copy of the session to damage.
  static fs::path CopySession(const std::string& name) {
    const fs::path to = root_ / name;
    fs::copy(session_, to, fs::copy_options::recursive);
    return to;
  }
  // A run that must fail at validate: exit 1, the error line names the stage and says `what`, and
  // the output folder was not made.
  static void ExpectValidateError(const std::string& args, const fs::path& out, const std::string& what) {
    auto r = RunTool("server/tools/hair-reconstruct", args);
    EXPECT_EQ(r.exit_code, 1) << r.out;
    const auto events = Events(r.out);
    ASSERT_FALSE(events.empty()) << r.out;
    EXPECT_EQ(events.back().kind, ReconstructEventKind::kError) << r.out;
    EXPECT_EQ(events.back().stage, "validate");
    EXPECT_NE(events.back().message.find("hair-reconstruct: stage validate: "), std::string::npos) << events.back().message;
    EXPECT_NE(events.back().message.find(what), std::string::npos) << events.back().message;
    EXPECT_NE(events.back().message.find("expected"), std::string::npos) << events.back().message;
    EXPECT_FALSE(fs::exists(out)) << out;
  }
  static testing::ScopedTempDir* tmp_;
  static fs::path root_, session_, truth_, rig_;
  static bool blender_;
  static testing::ToolRun first_;
};
testing::ScopedTempDir* Reconstruct::tmp_ = nullptr;
fs::path Reconstruct::root_, Reconstruct::session_, Reconstruct::truth_, Reconstruct::rig_;
bool Reconstruct::blender_ = false;
testing::ToolRun Reconstruct::first_;

std::vector<std::string> StageNames(const json& summary) {
  std::vector<std::string> names;
  for (const json& s : summary["stages"]) names.push_back(s["name"]);
  return names;
}

TEST_F(Reconstruct, OneCommandWritesEveryOutputAndSummary) {
  ASSERT_FALSE(session_.empty());
  if (!blender_) std::printf("blender is not installed: the render stage and its files are not checked (--no-render)\n");
  ASSERT_EQ(first_.exit_code, 0) << first_.out;
  const auto events = Events(first_.out);
  ASSERT_FALSE(events.empty());
  const ReconstructEvent& done = events.back();
  ASSERT_EQ(done.kind, ReconstructEventKind::kDone) << first_.out;
  EXPECT_TRUE(done.reused.empty());
  const fs::path out = root_ / "recon";
  EXPECT_EQ(fs::path(done.out), out);
  EXPECT_EQ(fs::path(done.summary), out / "summary.json");
  // Each stage: running, then progress within [0, 1] with a rising overall fraction, then done.
  double overall = 0;
  int stage_done = 0;
  for (const ReconstructEvent& e : events) {
    if (e.kind == ReconstructEventKind::kProgress) {
      EXPECT_GE(e.fraction, 0.0);
      EXPECT_LE(e.fraction, 1.0);
      EXPECT_GE(e.overall, overall - 1e-9) << e.stage << " " << e.step;
      overall = e.overall;
    }
    if (e.kind == ReconstructEventKind::kStage && e.state == "done") ++stage_done;
  }
  EXPECT_GT(overall, 0.9);

  // DESIGN §5's reconstruction folder, flat.
  std::vector<std::string> files = {"fused.ply",          "station-1.ply",         "fusion.json",   "rig-fused.yaml", "hair_cloud.ply", "mask-1.png",
                                    "overlay-mask-4.png", "overlay-strands-2.png", "skull.json",    "strands.json",   "strands.hair",   "strands.obj",
                                    "export.json",        "summary.json",          "accuracy.json", "report.html"};
  if (blender_)
    for (const char* f : {"scene.blend", "render.png", "render_station-1.png", "render_station-4.png", "render.json"}) files.push_back(f);
  for (const std::string& f : files) EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // Nothing half-done or temporary is left in it.
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string n = e.path().filename().string();
    EXPECT_TRUE(n.rfind(".staging-", 0) != 0 && n.rfind(".failed-", 0) != 0 && n.find(".tmp") == std::string::npos) << n;
  }

  const json s = ReadJson(out / "summary.json");
  ASSERT_TRUE(s.value("ok", false)) << s.dump(1);
  std::vector<std::string> expected = {"fuse", "strands", "export"};
  if (blender_) expected.push_back("render");
  expected.push_back("accuracy");
  expected.push_back("report");
  const std::vector<std::string> names = StageNames(s);
  EXPECT_EQ(names, expected);
  EXPECT_EQ(stage_done, int(names.size()));
  for (const json& st : s["stages"]) {
    SCOPED_TRACE(st["name"].get<std::string>());
    EXPECT_FALSE(st["reused"].get<bool>());
    EXPECT_NE(st["termination"], "failed");
    EXPECT_EQ(st["key"].get<std::string>().size(), 64u);
    EXPECT_GT(st["time_s"].get<double>(), 0.0);
    EXPECT_TRUE(st["summary"].is_object() && !st["summary"].empty());
    EXPECT_FALSE(st["outputs"].empty());
    EXPECT_TRUE(fs::exists(out / ".cache" / (st["name"].get<std::string>() + ".json")));
  }
  EXPECT_EQ(s["session"], session_.string());
  EXPECT_GT(s["total_time_s"].get<double>(), 0.0);
  EXPECT_GT(s["stages"][1]["summary"]["final_strands"].get<int>(), 50);
  if (blender_) {
    EXPECT_EQ(s["stages"][3]["summary"]["stations"].size(), 4u);
  }
}

TEST_F(Reconstruct, ARerunReusesEveryStage) {
  ASSERT_EQ(first_.exit_code, 0) << first_.out;
  const fs::path out = root_ / "recon";
  const json before = ReadJson(out / "summary.json");
  auto r = RunTool("server/tools/hair-reconstruct", Args(out));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto events = Events(r.out);
  ASSERT_FALSE(events.empty());
  std::vector<std::string> reused_lines;
  for (const ReconstructEvent& e : events) {
    EXPECT_FALSE(e.kind == ReconstructEventKind::kStage && e.state != "reused") << e.stage << " " << e.state;
    if (e.kind == ReconstructEventKind::kStage) reused_lines.push_back(e.stage);
  }
  ASSERT_EQ(events.back().kind, ReconstructEventKind::kDone);
  const std::vector<std::string> names = StageNames(before);
  EXPECT_EQ(events.back().reused, names);
  EXPECT_EQ(reused_lines, names);
  const json s = ReadJson(out / "summary.json");
  EXPECT_EQ(s["reused"].get<std::vector<std::string>>(), names);
  // The reused stages carry the summaries and keys of the run that made them.
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(s["stages"][i]["key"], before["stages"][i]["key"]);
    EXPECT_EQ(s["stages"][i]["summary"], before["stages"][i]["summary"]);
  }
  std::printf("first run %.1f s, rerun %.1f s (every stage reused)\n", before["total_time_s"].get<double>(), s["total_time_s"].get<double>());
}

TEST_F(Reconstruct, AChangedStrandOptionRerunsFromTheStrandStage) {
  ASSERT_EQ(first_.exit_code, 0) << first_.out;
  const fs::path out = root_ / "recon-thesis";
  fs::copy(root_ / "recon", out, fs::copy_options::recursive);
  // --no-render keeps this run short; the render stage's reuse is ARerunReusesEveryStage's.
  auto r = RunTool("server/tools/hair-reconstruct",
                   session_.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render --segmentation thesis");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto events = Events(r.out);
  ASSERT_EQ(events.back().kind, ReconstructEventKind::kDone);
  EXPECT_EQ(events.back().reused, std::vector<std::string>{"fuse"});
  const json s = ReadJson(out / "summary.json");
  ASSERT_GE(s["stages"].size(), 3u);
  EXPECT_TRUE(s["stages"][0]["reused"].get<bool>());
  EXPECT_FALSE(s["stages"][1]["reused"].get<bool>());
  EXPECT_EQ(s["stages"][1]["why_rerun"], "its inputs or options changed");
  EXPECT_EQ(s["stages"][1]["summary"]["segmentation"], "thesis");
  EXPECT_FALSE(s["stages"][2]["reused"].get<bool>());
  EXPECT_EQ(s["stages"][2]["why_rerun"], "a stage before it ran");
  // An output altered behind the cache's back reruns its stage, and the stages after it.
  {
    std::fstream f(out / "strands.obj", std::ios::in | std::ios::out);
    const char c = char(f.get());
    f.seekp(0);
    f.put(c == '#' ? '%' : '#');
  }
  r = RunTool("server/tools/hair-reconstruct",
              session_.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render --segmentation thesis");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(Events(r.out).back().reused, (std::vector<std::string>{"fuse", "strands"})) << r.out;
  EXPECT_NE(ReadJson(out / "summary.json")["stages"][2]["why_rerun"].get<std::string>().find("strands.obj"), std::string::npos);
}

// Also the allowed missing station: the session lacks station 4, and fusion goes on without it.
TEST_F(Reconstruct, SigtermCancelsTheRunningStageAndLeavesItsFilesOut) {
  ASSERT_FALSE(session_.empty());
  const fs::path copy = CopySession("cancel-missing-4");
  json m = ReadJson(copy / "manifest.json");
  m["stations"][3]["present"] = false;
  m["stations"][3]["missing_reason"] = "no heartbeat for 10 s";
  std::ofstream(copy / "manifest.json") << m.dump(2);
  const fs::path out = root_ / "recon-cancel";
  const fs::path log = root_ / "cancel.log";
  const std::string tool = testing::BuiltTool("server/tools/hair-reconstruct").string();
  const std::vector<std::string> args = {tool,     copy.string(), "--calibration",           rig_.string(), "--out", out.string(),
                                         "--json", "--no-render", "--allow-missing-stations"};
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(tool.c_str(), argv.data());
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  // Wait for the strand stage's first view, then SIGTERM.
  auto log_text = [&] {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  bool seen = false;
  for (int i = 0; i < 1200 && !seen; ++i) {
    seen = log_text().find("\"segmented view 1 of") != std::string::npos;
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(seen) << log_text();
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 143) << log_text();
  const auto events = Events(log_text());
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().kind, ReconstructEventKind::kCancelled);
  EXPECT_EQ(events.back().stage, "strands");
  // fuse finished, on stations 1-3, and is in the folder; nothing of the cancelled strand stage is.
  EXPECT_TRUE(fs::exists(out / "fused.ply"));
  EXPECT_TRUE(fs::exists(out / "station-3.ply"));
  EXPECT_FALSE(fs::exists(out / "station-4.ply"));
  EXPECT_FALSE(fs::exists(out / "strands.json"));
  EXPECT_FALSE(fs::exists(out / "mask-1.png"));
  EXPECT_FALSE(fs::exists(out / ".staging-strands"));
  EXPECT_FALSE(fs::exists(out / ".cache" / "strands.json"));
  const json s = ReadJson(out / "summary.json");
  EXPECT_FALSE(s.value("ok", true));
  EXPECT_EQ(s["failed_stage"], "strands");
}

TEST_F(Reconstruct, AMissingStationIsAnError) {
  const fs::path copy = CopySession("missing-4");
  json m = ReadJson(copy / "manifest.json");
  m["stations"][3]["present"] = false;
  m["stations"][3]["missing_reason"] = "no heartbeat for 10 s";
  std::ofstream(copy / "manifest.json") << m.dump(2);
  const fs::path out = root_ / "out-missing";
  ExpectValidateError(copy.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render", out,
                      "station 4 is missing from the session (manifest: no heartbeat for 10 s)");
}

TEST_F(Reconstruct, ARigThatDoesNotMatchTheSessionIsAnError) {
  // Station 1's DSLR 4752 px wide in the session, 4000 in this rig.
  std::ifstream in(rig_);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = std::regex_replace(ss.str(), std::regex("width: 4752"), "width: 4000", std::regex_constants::format_first_only);
  ASSERT_NE(text, ss.str());
  const fs::path rig = root_ / "rig-4000.yaml";
  std::ofstream(rig) << text;
  const fs::path out = root_ / "out-rig";
  ExpectValidateError(session_.string() + " --calibration " + rig.string() + " --out " + out.string() + " --json --no-render", out,
                      "station 1: dslr.jpg is 4752x3168 but the rig's DSLR intrinsics are 4000x3168");
}

TEST_F(Reconstruct, AFileWhoseSha256DiffersFromTheManifestIsAnError) {
  const fs::path copy = CopySession("flipped");
  const fs::path f = copy / "station-2" / "kinect_rgb.png";
  {
    std::fstream io(f, std::ios::in | std::ios::out | std::ios::binary);
    io.seekg(4000);
    const char c = char(io.get());
    io.seekp(4000);
    io.put(char(c ^ 0x5a));
  }
  const fs::path out = root_ / "out-flipped";
  ExpectValidateError(copy.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render", out,
                      "station-2/kinect_rgb.png");
  auto r =
      RunTool("server/tools/hair-reconstruct", copy.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render");
  EXPECT_NE(r.out.find("sha256"), std::string::npos) << r.out;
}

TEST_F(Reconstruct, ACalibrationSessionIsNotAHairSession) {
  auto sim = RunTool("server/tools/hair-sim", "--out " + (root_ / "calsim").string() +
                                                  " --calibration --pair-poses 1 --intrinsic-poses 0 --no-dslr --no-contact-sheet --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  const fs::path calib = json::parse(sim.out)["sessions"][0]["session"].get<std::string>();
  const fs::path out = root_ / "out-calib";
  ExpectValidateError(calib.string() + " --calibration " + rig_.string() + " --out " + out.string() + " --json --no-render", out,
                      "is a calibration session (manifest kind CAPTURE_KIND_CALIBRATION)");
}

TEST_F(Reconstruct, BadArgumentsExitWithTwo) {
  auto r = RunTool("server/tools/hair-reconstruct",
                   session_.string() + " --calibration " + rig_.string() + " --out " + (root_ / "x").string() + " --json --quality ultra");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_FALSE(fs::exists(root_ / "x"));
  const fs::path out = root_ / "out-nocal";
  ExpectValidateError(session_.string() + " --calibration " + (root_ / "nope.yaml").string() + " --out " + out.string() + " --json --no-render", out,
                      "nope.yaml does not exist");
}

}  // namespace
}  // namespace hair
