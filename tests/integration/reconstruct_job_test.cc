// hairctl reconstruct: a real hair-server runs the real hair-reconstruct on a simulated hair
// session of its store as a job; a second job queues behind it, a cancelled job ends cancelled
// with its child gone, a failing session fails with its stage, and the operator's mistakes
// (an unknown session, a calibration session, an unknown rig) are clear errors at once.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "common/io/file_util.h"
#include "common/io/session_store.h"
#include "tests/integration/child_process.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;
namespace fs = std::filesystem;

// The pids of running hair-reconstruct processes whose command line names out.
std::vector<pid_t> ReconstructProcessesFor(const std::string& out) {
  std::vector<pid_t> pids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline");
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ifstream st(e.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(st)), std::istreambuf_iterator<char>());
    if (cmd.find("hair-reconstruct") != std::string::npos && cmd.find(out) != std::string::npos && stat.find(") Z ") == std::string::npos)
      pids.push_back(std::stoi(name));
  }
  return pids;
}

class ReconstructJob : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = new testing::ScopedTempDir("hair-reconstruct-job");
    auto sim = RunTool("server/tools/hair-sim", "--out " + (dir_->path() / "sim").string() + " --strands 2000 --no-contact-sheet --json");
    ASSERT_EQ(sim.exit_code, 0) << sim.out;
    session_ = new std::string(fs::path(json::parse(sim.out)["sessions"][0]["session"].get<std::string>()).filename().string());
    store_ = dir_->path() / "sim" / "sessions";
    // The rig goes into the server's calibration store as a calibrate job would have put it.
    fs::create_directories(dir_->path() / "calibrations");
    fs::copy_file(dir_->path() / "sim" / "truth" / "rig.yaml", dir_->path() / "calibrations" / "sim-rig.yaml");
    // A copy to cancel, and a copy with a file that no longer matches the manifest's sha256.
    fs::copy(store_ / *session_, store_ / (*session_ + "-to-cancel"), fs::copy_options::recursive);
    fs::copy(store_ / *session_, store_ / (*session_ + "-damaged"), fs::copy_options::recursive);
    std::ofstream(store_ / (*session_ + "-damaged") / "station-2" / "depth.png", std::ios::app) << "x";
    // A calibration session, which reconstruct refuses.
    auto w = SessionWriter::Begin(store_, "20261216T000000Z-board");
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    SessionManifest m;
    m.kind = "CAPTURE_KIND_CALIBRATION";
    m.label = "board";
    ASSERT_TRUE(w->Commit(m).ok());
  }
  static void TearDownTestSuite() {
    delete session_;
    delete dir_;
  }

 protected:
  void SetUp() override {
    const int base = hair::testing::FreeTcpPorts(2);
    operators_ = "tcp://127.0.0.1:" + std::to_string(base + 1);
    server_ = std::make_unique<testing::ChildProcess>(
        testing::BuiltTool("server/tools/hair-server").string(),
        std::vector<std::string>{"--insecure", "--stations", "tcp://127.0.0.1:" + std::to_string(base), "--operators", operators_, "--sessions",
                                 store_.string(), "--calibrations", (dir_->path() / "calibrations").string(), "--reconstructions", recon().string(),
                                 "--reconstruct-exe", testing::BuiltTool("server/tools/hair-reconstruct").string(),
                                 "--reconstruct-args=--no-render --segmentation thesis", "--cancel-grace-s", "3"},
        (dir_->path() / "server.log").string());
  }
  void TearDown() override {
    server_.reset();
    if (auto log = ReadFileText(dir_->path() / "server.log"); HasFailure() && log.ok()) std::printf("server log:\n%s\n", log->c_str());
  }
  static fs::path recon() { return dir_->path() / "reconstructions"; }
  testing::ToolRun Ctl(const std::string& args) const {
    return RunTool("server/tools/hairctl", "--insecure --timeout-ms " + testing::StretchedMsArg(10000) + " --server " + operators_ + " --json " + args);
  }
  // Starts a job without waiting; its id.
  std::string Start(const std::string& args) const {
    auto r = Ctl("reconstruct --no-wait " + args);
    EXPECT_EQ(r.exit_code, 0) << r.out;
    json j = json::parse(r.out, nullptr, false);
    return j.is_object() ? j.value("job_id", "") : "";
  }
  json Job(const std::string& id) const { return json::parse(Ctl("job " + id).out, nullptr, false); }
  // hairctl job ID --follow: the stages its progress lines named, and its last answer.
  json Follow(const std::string& id, std::set<std::string>* stages = nullptr) const {
    auto r = Ctl("job --follow " + id);
    std::string last;
    std::istringstream lines(r.out);
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("{\"event\"", 0) == 0) {
        if (stages) stages->insert(json::parse(line)["stage"].get<std::string>());
      } else {
        last += line + "\n";
      }
    }
    return json::parse(last, nullptr, false);
  }

  static inline testing::ScopedTempDir* dir_ = nullptr;
  static inline std::string* session_ = nullptr;
  static inline fs::path store_;
  std::string operators_;
  std::unique_ptr<testing::ChildProcess> server_;
};

TEST_F(ReconstructJob, RunsQueuesAndIsWatched) {
  testing::ChildProcess watch(testing::BuiltTool("server/tools/hairctl").string(),
                              {"--insecure", "--server", operators_, "--json", "watch", "--interval-ms", "200", "--for-s", "110"},
                              (dir_->path() / "watch.log").string());
  const auto start = std::chrono::steady_clock::now();
  const std::string first = Start(*session_);  // the newest rig of the store: the only one
  const std::string second = Start(*session_ + " --calibration sim-rig");
  ASSERT_FALSE(first.empty() || second.empty());
  EXPECT_EQ(Job(second)["state"], "queued") << "one job at a time; the second waits for the first";
  json listed = json::parse(Ctl("jobs").out, nullptr, false);
  ASSERT_EQ(listed["jobs"].size(), 2u) << listed.dump();
  EXPECT_EQ(listed["jobs"][0]["job_id"], first);

  std::set<std::string> stages;
  json done = Follow(first, &stages);
  const double first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  EXPECT_EQ(done["result"], (recon() / *session_).string());
  EXPECT_TRUE(stages.count("fuse") && stages.count("strands")) << "progress named the stages as they ran";
  for (const char* f : {"summary.json", "fused.ply", "strands.hair", "strands.json"}) EXPECT_TRUE(fs::exists(recon() / *session_ / f)) << f;
  EXPECT_TRUE(fs::exists(recon() / (*session_ + ".log"))) << "the child's stderr is kept beside its output";

  json again = Follow(second);
  const double both_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(again.value("state", ""), "succeeded") << again.dump();
  EXPECT_NE(again["message"].get<std::string>().find("reused fuse, strands"), std::string::npos) << again.dump();
  std::printf("first job %.1f s (hair-reconstruct --no-render), the queued second %.1f s more, every stage reused\n", first_s, both_s - first_s);

  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  watch.Stop();
  std::set<std::string> seen;
  std::istringstream lines(watch.Log());
  for (std::string line; std::getline(lines, line);) {
    json e = json::parse(line, nullptr, false);
    if (e.is_object() && e.value("event", "") == "job") seen.insert(e["job_id"].get<std::string>() + " " + e["state"].get<std::string>());
  }
  for (const std::string& id : {first, second}) EXPECT_TRUE(seen.count(id + " succeeded")) << id << "\n" << watch.Log();
  EXPECT_TRUE(seen.count(second + " queued")) << watch.Log();
}

TEST_F(ReconstructJob, ACancelledJobEndsCancelledAndItsChildIsGone) {
  const std::string id = Start(*session_ + "-to-cancel");
  ASSERT_FALSE(id.empty());
  const std::string out = (recon() / (*session_ + "-to-cancel")).string();
  json p;
  for (int i = 0; i < testing::StretchedCount(300); ++i) {  // until the child works on a stage
    p = Job(id);
    if (p.value("state", "") == "running" && p.value("stage", "") != "starting" && !ReconstructProcessesFor(out).empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(p.value("state", ""), "running") << p.dump();
  ASSERT_FALSE(ReconstructProcessesFor(out).empty());
  const auto asked = std::chrono::steady_clock::now();
  auto c = Ctl("cancel " + id);
  EXPECT_EQ(c.exit_code, 0) << c.out;
  json end = Follow(id);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
  EXPECT_EQ(end.value("state", ""), "cancelled") << end.dump();
  EXPECT_TRUE(ReconstructProcessesFor(out).empty()) << "the cancelled hair-reconstruct is gone";
  std::printf("cancelled in stage %s within %.2f s: %s\n", end.value("stage", "").c_str(), took_s, end.value("message", "").c_str());
  // Nothing of the stage it was cancelled in; a summary, if any, says the run did not finish.
  EXPECT_FALSE(fs::exists(fs::path(out) / "fused.ply"));
  if (auto summary = ReadFileText(fs::path(out) / "summary.json"); summary.ok()) {
    EXPECT_FALSE(json::parse(*summary, nullptr, false).value("ok", true)) << *summary;
  }
}

TEST_F(ReconstructJob, AFailureNamesItsStageAndTheMistakesAreClearErrors) {
  const std::string id = Start(*session_ + "-damaged");
  json failed = Follow(id);
  EXPECT_EQ(failed.value("state", ""), "failed") << failed.dump();
  EXPECT_FALSE(failed.value("stage", "").empty()) << failed.dump();
  EXPECT_NE(failed.value("message", "").find("sha256"), std::string::npos) << failed.dump();
  std::printf("damaged session: failed in stage '%s': %s\n", failed.value("stage", "").c_str(), failed.value("message", "").c_str());

  auto unknown = Ctl("reconstruct 20261216T000000Z-nothing");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.out.find("is not in the store"), std::string::npos) << unknown.out;
  auto calibration = Ctl("reconstruct 20261216T000000Z-board");
  EXPECT_EQ(calibration.exit_code, 2);
  EXPECT_NE(calibration.out.find("is a calibration session, not a hair session"), std::string::npos) << calibration.out;
  auto rig = Ctl("reconstruct " + *session_ + " --calibration no-such-rig");
  EXPECT_NE(rig.out.find("rig 'no-such-rig' is not in the calibration store"), std::string::npos) << rig.out;
  auto path = Ctl("reconstruct ../sessions");
  EXPECT_NE(path.out.find("not a path"), std::string::npos) << path.out;
  EXPECT_NE(Ctl("job reconstruct-99").out.find("no job 'reconstruct-99'"), std::string::npos);
}

}  // namespace
}  // namespace hair
