// A reconstruct job's child: hair-reconstruct's JSON lines read (bad lines are data, not a
// crash), its progress shown, and the run's end told apart. The runs here are real /bin/sh
// children that print the protocol; tests/integration/reconstruct_job_test.cc runs the real tool.
#include "server/service/reconstruct_job.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "common/io/file_util.h"
#include "tests/support/test_data.h"

namespace hair::service {
namespace {

namespace fs = std::filesystem;
using K = ReconstructEventKind;

// The job reads the child's lines with the protocol's own parser (server/pipeline/reconstruct_events.h).
Result<ReconstructEvent> Parse(const std::string& line) { return pipeline::ParseReconstructEventLine(line); }

TEST(ParseReconstructEventLine, ReadsEveryEventTheJobActsOn) {
  auto stage = Parse(R"({"event":"stage","stage":"fuse","index":1,"count":6,"state":"running","time_s":1.2})");
  ASSERT_TRUE(stage.ok()) << stage.status().ToString();
  EXPECT_EQ(stage->kind, K::kStage);
  EXPECT_EQ(stage->stage, "fuse");
  EXPECT_EQ(stage->index, 1);
  EXPECT_EQ(stage->count, 6);
  EXPECT_EQ(stage->state, "running");
  auto progress = Parse(R"({"event":"progress","stage":"strands","fraction":0.5,"overall":0.42,"step":"view 2 of 4"})");
  ASSERT_TRUE(progress.ok());
  EXPECT_EQ(progress->kind, K::kProgress);
  EXPECT_DOUBLE_EQ(progress->overall, 0.42);
  EXPECT_EQ(progress->step, "view 2 of 4");
  auto done = Parse(R"({"event":"done","out":"/r/s","summary":"/r/s/summary.json","reused":["fuse","strands"],"time_s":3})");
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->kind, K::kDone);
  EXPECT_EQ(done->out, "/r/s");
  EXPECT_EQ(done->reused, (std::vector<std::string>{"fuse", "strands"}));
  auto error = Parse(R"({"event":"error","stage":"strands","message":"station 3: no hair pixels"})");
  ASSERT_TRUE(error.ok());
  EXPECT_EQ(error->kind, K::kError);
  EXPECT_EQ(error->message, "station 3: no hair pixels");
  auto cancelled = Parse(R"({"event":"cancelled","stage":"render"})");
  ASSERT_TRUE(cancelled.ok());
  EXPECT_EQ(cancelled->kind, K::kCancelled);
  EXPECT_EQ(cancelled->stage, "render");
}

TEST(ParseReconstructEventLine, ABadLineIsAnErrorNotACrash) {
  for (const char* line :
       {"Segmentation fault", R"({"event":"stage","stage":"fuse")", "[1,2]", R"({"stage":"fuse"})", R"({"event":"exploded"})", R"({"event":7})",
        R"({"event":"progress","stage":"s","fraction":0.1,"overall":"half"})", R"({"event":"done","out":"/r","summary":"/r/s.json","reused":"fuse"})",
        R"({"event":"stage","index":1})", "\xff\xfe{\"event\"", ""}) {
    auto r = Parse(line);
    ASSERT_FALSE(r.ok()) << line;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << line;
    EXPECT_NE(r.status().message().find("expected one JSON object"), std::string::npos) << r.status().message();
  }
}

TEST(ApplyReconstructEvent, StagesAndProgressMoveTheFractionForwardOnly) {
  ReconstructProgress p;
  p = ApplyReconstructEvent(p, *Parse(R"({"event":"stage","stage":"fuse","index":1,"count":4,"state":"reused"})"));
  EXPECT_EQ(p.stage, "fuse");
  EXPECT_DOUBLE_EQ(p.fraction, 0.25);
  EXPECT_EQ(p.message, "stage 1 of 4, reused");
  p = ApplyReconstructEvent(p, *Parse(R"({"event":"stage","stage":"strands","index":2,"count":4,"state":"running"})"));
  EXPECT_EQ(p.stage, "strands");
  EXPECT_DOUBLE_EQ(p.fraction, 0.25);
  p = ApplyReconstructEvent(p, *Parse(R"({"event":"progress","stage":"strands","fraction":0.2,"overall":0.4,"step":"view 2 of 4"})"));
  EXPECT_DOUBLE_EQ(p.fraction, 0.4);
  EXPECT_EQ(p.message, "view 2 of 4");
  p = ApplyReconstructEvent(p, *Parse(R"({"event":"progress","stage":"strands","fraction":0.6,"overall":0.3,"step":"view 3 of 4"})"));
  EXPECT_DOUBLE_EQ(p.fraction, 0.4) << "never backwards";
  p = ApplyReconstructEvent(p, *Parse(R"({"event":"done","out":"/r","summary":"/r/summary.json","reused":[]})"));
  EXPECT_EQ(p.stage, "done");
  EXPECT_DOUBLE_EQ(p.fraction, 1);
}

// A stand-in hair-reconstruct: a shell script that prints the protocol.
class ReconstructProcessTest : public ::testing::Test {
 protected:
  ReconstructProcessOptions Script(const std::string& body) {
    const fs::path exe = dir_.path() / ("child-" + std::to_string(++n_) + ".sh");
    EXPECT_TRUE(WriteFileAtomic(exe, "#!/bin/sh\n" + body).ok());
    fs::permissions(exe, fs::perms::owner_all);
    ReconstructProcessOptions o;
    o.executable = exe;
    o.args = {"SESSION", "--json"};
    o.log_path = dir_.path() / ("child-" + std::to_string(n_) + ".log");
    o.cancel_grace_s = 0.3;
    return o;
  }
  Result<ReconstructOutcome> Run(const ReconstructProcessOptions& o) {
    return RunReconstructProcess(
        o, cancel_, [this](const ReconstructEvent& e) { events_.push_back(e); },
        [this](const std::string& line, const Status& why) { bad_.push_back(line + " | " + why.message()); });
  }
  testing::ScopedTempDir dir_{"hair-reconstruct-job"};
  int n_ = 0;
  std::atomic<bool> cancel_{false};
  std::vector<ReconstructEvent> events_;
  std::vector<std::string> bad_;
};

TEST(ReconstructProcessOptions, ValidateNamesWhatIsWrong) {
  ReconstructProcessOptions o;
  EXPECT_NE(o.Validate().message().find("no hair-reconstruct executable"), std::string::npos);
  o.executable = "/nonexistent/hair-reconstruct";
  EXPECT_NE(o.Validate().message().find("is not an executable file"), std::string::npos);
  o.executable = "/bin/true";
  o.log_path = "/tmp/x.log";
  EXPECT_TRUE(o.Validate().ok());
  o.cancel_grace_s = 0;
  EXPECT_FALSE(o.Validate().ok());
}

TEST_F(ReconstructProcessTest, ARunThatEndsDoneGivesItsOutputAndEveryLineOnTheWay) {
  auto o = Script(R"(echo "args: $*" >&2
echo '{"event":"stage","stage":"fuse","index":1,"count":2,"state":"running"}'
echo 'a line that is not JSON'
echo '{"event":"progress","stage":"fuse","fraction":0.6,"overall":0.3,"step":"station 2 of 4"}'
printf '{"event":"stage","stage":"strands","ind'
sleep 0.2
echo 'ex":2,"count":2,"state":"reused"}'
echo '{"event":"done","out":"/r/s","summary":"/r/s/summary.json","reused":["strands"],"time_s":0.3}'
)");
  auto r = Run(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->end, ReconstructOutcome::End::kDone);
  EXPECT_EQ(r->out, "/r/s");
  EXPECT_EQ(r->reused, std::vector<std::string>{"strands"});
  EXPECT_EQ(r->exit_code, 0);
  ASSERT_EQ(events_.size(), 4u) << "a line cut across two writes is read whole";
  EXPECT_EQ(events_[2].stage, "strands");
  EXPECT_EQ(events_[2].index, 2);
  ASSERT_EQ(bad_.size(), 1u);
  EXPECT_EQ(bad_[0].rfind("a line that is not JSON | progress line 'a line that is not JSON': not a JSON object", 0), 0u) << bad_[0];
  EXPECT_EQ(*ReadFileText(o.log_path), "args: SESSION --json\n") << "stderr goes to the log";
}

TEST_F(ReconstructProcessTest, AnErrorLineGivesItsStageAndMessage) {
  auto r = Run(Script(R"(echo '{"event":"stage","stage":"fuse","index":1,"count":2,"state":"running"}'
echo '{"event":"error","stage":"strands","message":"station 3 is missing from the session"}'
exit 1
)"));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->end, ReconstructOutcome::End::kFailed);
  EXPECT_EQ(r->stage, "strands");
  EXPECT_EQ(r->message, "station 3 is missing from the session");
  EXPECT_EQ(r->exit_code, 1);
}

TEST_F(ReconstructProcessTest, AChildThatDiesWithoutAnErrorLineIsToldByItsExitAndItsLog) {
  auto o = Script(R"(echo '{"event":"stage","stage":"render","index":4,"count":6,"state":"running"}'
echo 'blender: out of memory' >&2
echo '' >&2
exit 3
)");
  auto r = Run(o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->end, ReconstructOutcome::End::kFailed);
  EXPECT_EQ(r->stage, "render");
  EXPECT_NE(r->message.find("exited with status 3 without an error line"), std::string::npos) << r->message;
  EXPECT_NE(r->message.find(": blender: out of memory"), std::string::npos) << r->message;
  auto killed = Run(Script("kill -SEGV $$\n"));
  ASSERT_TRUE(killed.ok());
  EXPECT_EQ(killed->end, ReconstructOutcome::End::kFailed);
  EXPECT_EQ(killed->exit_code, 128 + SIGSEGV);
  EXPECT_NE(killed->message.find("was killed by signal 11"), std::string::npos) << killed->message;
  EXPECT_NE(killed->message.find("is empty"), std::string::npos) << killed->message;
  auto quiet_done = Run(Script("exit 0\n"));
  ASSERT_TRUE(quiet_done.ok());
  EXPECT_EQ(quiet_done->end, ReconstructOutcome::End::kFailed) << "exit 0 without a done line is not a reconstruction";
}

TEST_F(ReconstructProcessTest, CancelSendsSigtermAndTheChildSaysCancelled) {
  auto o = Script(R"(trap 'echo "{\"event\":\"cancelled\",\"stage\":\"strands\"}"; exit 143' TERM
echo '{"event":"stage","stage":"strands","index":2,"count":6,"state":"running"}'
while :; do sleep 0.05; done
)");
  std::thread canceller([this] {
    while (events_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    cancel_ = true;
  });
  auto r = Run(o);
  canceller.join();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->end, ReconstructOutcome::End::kCancelled);
  EXPECT_EQ(r->stage, "strands");
  EXPECT_EQ(r->exit_code, 143);
  EXPECT_NE(r->message.find("stopped on SIGTERM"), std::string::npos) << r->message;
}

TEST_F(ReconstructProcessTest, AChildThatIgnoresSigtermIsKilledWithItsChildrenAfterTheGrace) {
  const fs::path pid_file = dir_.path() / "grandchild.pid";
  auto o = Script("trap '' TERM\nsleep 600 &\necho $! > " + pid_file.string() +
                  "\necho '{\"event\":\"stage\",\"stage\":\"render\",\"index\":4,\"count\":6,\"state\":\"running\"}'\nwait\nwait\n");
  std::thread canceller([this] {
    while (events_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    cancel_ = true;
  });
  auto r = Run(o);
  canceller.join();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->end, ReconstructOutcome::End::kCancelled);
  EXPECT_EQ(r->exit_code, 128 + SIGKILL);
  EXPECT_NE(r->message.find("was killed"), std::string::npos) << r->message;
  const pid_t grandchild = std::stoi(*ReadFileText(pid_file));
  // Gone, or a zombie its new parent has not reaped yet.
  auto alive = [grandchild] {
    auto stat = ReadFileText("/proc/" + std::to_string(grandchild) + "/stat");
    return stat.ok() && stat->find(") Z ") == std::string::npos;
  };
  for (int i = 0; i < 50 && alive(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE(alive()) << "the child's own children are killed with it";
}

TEST_F(ReconstructProcessTest, AChildThatExitsWhileItsOwnChildHoldsThePipeStillEnds) {
  const fs::path pid_file = dir_.path() / "left-behind.pid";
  auto r = Run(Script("sleep 600 &\necho $! > " + pid_file.string() +
                      "\necho '{\"event\":\"done\",\"out\":\"/r\",\"summary\":\"/r/summary.json\",\"reused\":[]}'\nexit 0\n"));
  kill(std::stoi(*ReadFileText(pid_file)), SIGKILL);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->end, ReconstructOutcome::End::kDone);
  EXPECT_LT(r->time_s, 300) << "the run ends with the child, not with the sleep it left holding the pipe";
}

TEST_F(ReconstructProcessTest, AnExecutableThatCannotStartIsAnError) {
  ReconstructProcessOptions o;
  o.executable = dir_.path() / "missing";
  o.log_path = dir_.path() / "missing.log";
  EXPECT_FALSE(Run(o).ok());
}

}  // namespace
}  // namespace hair::service
