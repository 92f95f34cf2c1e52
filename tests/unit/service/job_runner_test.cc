// The job runner with a stand-in for the calibration: requests checked at once, progress, cancel,
// failures as job states, and the rig written into the store atomically and never over a file.
#include "server/service/job_runner.h"
#include "server/service/reconstruct_job.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "tests/support/test_data.h"

namespace hair::service {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kWall = 1'797'000'000'000'000'000;

void AddSession(const fs::path& root, const std::string& name, bool calibration) {
  auto w = SessionWriter::Begin(root, name);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  SessionManifest m;
  m.kind = calibration ? "CAPTURE_KIND_CALIBRATION" : "CAPTURE_KIND_HAIR";
  m.label = name;
  ASSERT_TRUE(w->Commit(m).ok());
}

RigCalibration OneStationRig() {
  RigCalibration rig;
  rig.stations.resize(1);
  rig.stations[0].station_id = 1;
  const Intrinsics k{640, 480, 575.8, 575.8, 319.5, 239.5, {0, 0, 0, 0, 0}};
  rig.stations[0].depth = rig.stations[0].ir = rig.stations[0].rgb = rig.stations[0].dslr = k;
  rig.source = "job_runner_test";
  return rig;
}

// Waits for a job to finish; a job runner test that hangs is a failure, not a stuck suite.
net::JobProgress WaitFinished(const JobRunner& jobs, const std::string& id) {
  for (int i = 0; i < 500; ++i) {
    auto p = jobs.Progress(id);
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    if (!p.ok() || net::IsFinished(p->state)) return p.ok() ? *p : net::JobProgress{};
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ADD_FAILURE() << "job " << id << " did not finish within 5 s";
  return {};
}

// Waits for a job to leave the queue.
void WaitRunning(const JobRunner& jobs, const std::string& id) {
  for (int i = 0; i < 500 && jobs.Progress(id)->state == net::JobState::kQueued; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_NE(jobs.Progress(id)->state, net::JobState::kQueued);
}

class JobRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.session_root = dir_.path() / "sessions";
    options_.calibration_root = dir_.path() / "calibrations";
    AddSession(options_.session_root, "20261211T100000Z-board-1", true);
    AddSession(options_.session_root, "20261211T100100Z-board-2", true);
    AddSession(options_.session_root, "20261211T100200Z-head", false);
  }
  net::CalibrateRequest Request(const std::string& name) const { return {{"20261211T100000Z-board-1", "20261211T100100Z-board-2"}, name}; }

  testing::ScopedTempDir dir_{"hair-job-runner"};
  JobRunnerOptions options_;
};

TEST(JobRunnerOptions, DefaultsAreValid) { EXPECT_TRUE(JobRunnerOptions{}.Validate().ok()); }

TEST_F(JobRunnerTest, ARequestIsCheckedAtOnce) {
  std::atomic<int> runs{0};
  JobRunner jobs(options_, [&](const std::vector<fs::path>&, const JobReporter&) -> Result<RigCalibrationOutput> {
    ++runs;
    return Internal("not to be run");
  });
  auto message = [&](const net::CalibrateRequest& r) { return jobs.StartCalibration(r, kWall).status().message(); };
  EXPECT_NE(message({}).find("at least one calibration session"), std::string::npos);
  EXPECT_NE(message({{"../sessions"}, ""}).find("not a path"), std::string::npos);
  EXPECT_NE(message({{"20261211T000000Z-nothing"}, ""}).find("is not in the store"), std::string::npos);
  EXPECT_NE(message({{"20261211T100200Z-head"}, ""}).find("is a hair session, not a calibration session"), std::string::npos);
  EXPECT_NE(message(Request("rig/../x")).find("use letters, digits"), std::string::npos);
  fs::create_directories(options_.calibration_root);
  ASSERT_TRUE(WriteFileAtomic(options_.calibration_root / "taken.yaml", "kept\n").ok());
  EXPECT_NE(message(Request("taken.yaml")).find("taken.yaml already exists; choose another --name"), std::string::npos);
  EXPECT_EQ(runs, 0);
}

TEST_F(JobRunnerTest, ARunnerWithoutCalibrationWorkRefusesCalibrateRequests) {
  JobRunner jobs(options_);
  auto r = jobs.StartCalibration(Request("rig-a"), kWall);
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("started without the rig calibration"), std::string::npos) << r.status().message();
  // The request is still checked first: a bad one says what is wrong with it.
  EXPECT_NE(jobs.StartCalibration({{"../sessions"}, ""}, kWall).status().message().find("not a path"), std::string::npos);
  EXPECT_TRUE(jobs.List().jobs.empty()) << "nothing was queued";
}

TEST_F(JobRunnerTest, AJobReportsItsProgressAndWritesTheRig) {
  std::atomic<bool> release{false};
  std::vector<fs::path> seen;
  JobRunner jobs(options_, [&](const std::vector<fs::path>& sessions, const JobReporter& report) -> Result<RigCalibrationOutput> {
    seen = sessions;
    report("finding the boards (1 of 2 images)", 0.4);
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return RigCalibrationOutput{OneStationRig(), "2 stations calibrated\n"};
  });
  auto started = jobs.StartCalibration(Request(""), kWall);
  ASSERT_TRUE(started.ok()) << started.status().ToString();
  EXPECT_EQ(started->job_id.rfind("calibrate-", 0), 0u);
  net::JobProgress p;
  for (int i = 0; i < 500 && p.fraction == 0; ++i, std::this_thread::sleep_for(std::chrono::milliseconds(10))) p = *jobs.Progress(started->job_id);
  EXPECT_EQ(p.state, net::JobState::kRunning);
  EXPECT_EQ(p.stage, "finding the boards (1 of 2 images)");
  EXPECT_DOUBLE_EQ(p.fraction, 0.4);
  auto second = jobs.StartCalibration(Request("other"), kWall);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_EQ(jobs.Progress(second->job_id)->state, net::JobState::kQueued) << "one job runs at a time; the next waits";
  EXPECT_EQ(jobs.Progress(second->job_id)->stage, "queued behind 1 job");
  EXPECT_NE(jobs.StartCalibration(Request("other"), kWall).status().message().find("is to write"), std::string::npos)
      << "a name a queued job is to write is taken";
  release = true;
  EXPECT_EQ(WaitFinished(jobs, second->job_id).state, net::JobState::kSucceeded);
  ASSERT_EQ(jobs.List().jobs.size(), 2u);
  EXPECT_EQ(jobs.List().jobs[0].job_id, started->job_id);
  p = WaitFinished(jobs, started->job_id);
  EXPECT_EQ(p.state, net::JobState::kSucceeded);
  EXPECT_EQ(p.stage, "done");
  EXPECT_EQ(p.fraction, 1);
  EXPECT_EQ(p.message, "2 stations calibrated\n");
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], options_.session_root / "20261211T100000Z-board-1");
  // Named by the wall clock of the request, with ':' made '-'.
  const fs::path dest = fs::absolute(options_.calibration_root / "rig-2026-12-11T14-40-00.000Z.yaml");
  EXPECT_EQ(p.result_path, dest.string());
  auto rig = ReadRigCalibration(dest);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  EXPECT_EQ(rig->source, "job_runner_test");
  EXPECT_EQ(std::distance(fs::directory_iterator(options_.calibration_root), fs::directory_iterator()), 2) << "no temporary is left beside the rigs";
}

TEST_F(JobRunnerTest, ACancelledJobEndsCancelledAndWritesNothing) {
  JobRunner jobs(options_, [](const std::vector<fs::path>&, const JobReporter& report) -> Result<RigCalibrationOutput> {
    while (report("finding the boards", 0.1)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return Cancelled("stopped while finding the boards");
  });
  auto started = jobs.StartCalibration(Request("cancelled-rig"), kWall);
  ASSERT_TRUE(started.ok());
  WaitRunning(jobs, started->job_id);
  auto at_cancel = jobs.Cancel(started->job_id);
  ASSERT_TRUE(at_cancel.ok());
  EXPECT_EQ(at_cancel->job_id, started->job_id);
  net::JobProgress p = WaitFinished(jobs, started->job_id);
  EXPECT_EQ(p.state, net::JobState::kCancelled);
  EXPECT_EQ(p.stage, "cancelled");
  EXPECT_NE(p.message.find("stopped while finding the boards"), std::string::npos);
  EXPECT_FALSE(fs::exists(options_.calibration_root / "cancelled-rig.yaml"));
  EXPECT_TRUE(jobs.StartCalibration(Request("next"), kWall).ok()) << "a finished job does not block the next";
}

TEST_F(JobRunnerTest, ACancelledQueuedJobLeavesTheQueueAndNeverRuns) {
  std::atomic<bool> release{false};
  std::atomic<int> runs{0};
  JobRunner jobs(options_, [&](const std::vector<fs::path>&, const JobReporter& report) -> Result<RigCalibrationOutput> {
    ++runs;
    while (!release && report("finding the boards", 0.1)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return RigCalibrationOutput{OneStationRig(), "done"};
  });
  auto first = jobs.StartCalibration(Request("first"), kWall);
  auto second = jobs.StartCalibration(Request("second"), kWall);
  ASSERT_TRUE(first.ok() && second.ok());
  auto at_cancel = jobs.Cancel(second->job_id);
  ASSERT_TRUE(at_cancel.ok());
  EXPECT_EQ(at_cancel->state, net::JobState::kCancelled) << "a queued job is cancelled at once";
  release = true;
  EXPECT_EQ(WaitFinished(jobs, first->job_id).state, net::JobState::kSucceeded);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(runs, 1);
  EXPECT_FALSE(fs::exists(options_.calibration_root / "second.yaml"));
}

TEST_F(JobRunnerTest, AReconstructRequestIsCheckedAtOnce) {
  options_.reconstruct_executable = "/bin/true";
  JobRunner jobs(options_);
  auto message = [&](const net::ReconstructRequest& r) { return jobs.StartReconstruction(r).status().message(); };
  EXPECT_NE(message({"", ""}).find("needs a hair session"), std::string::npos);
  EXPECT_NE(message({"../x", ""}).find("not a path"), std::string::npos);
  EXPECT_NE(message({"/etc", ""}).find("not a path"), std::string::npos);
  // A name in the store that is a symlink out of it: a session elsewhere is not read.
  AddSession(dir_.path() / "elsewhere", "20261211T090000Z-outside", false);
  fs::create_directory_symlink(dir_.path() / "elsewhere" / "20261211T090000Z-outside", options_.session_root / "20261211T090000Z-linked");
  EXPECT_NE(message({"20261211T090000Z-linked", ""}).find("is outside " + options_.session_root.string()), std::string::npos)
      << message({"20261211T090000Z-linked", ""});
  EXPECT_NE(message({"20261211T000000Z-nothing", ""}).find("is not in the store"), std::string::npos);
  EXPECT_NE(message({"20261211T100000Z-board-1", ""}).find("is a calibration session, not a hair session"), std::string::npos);
  EXPECT_NE(message({"20261211T100200Z-head", ""}).find("no rig in the calibration store"), std::string::npos);
  ASSERT_TRUE(WriteRigIntoStore(options_.calibration_root / "rig-a.yaml", OneStationRig()).ok());
  EXPECT_NE(message({"20261211T100200Z-head", "rig-b"}).find("rig 'rig-b' is not in the calibration store"), std::string::npos);
  EXPECT_NE(message({"20261211T100200Z-head", "rig-b"}).find("(it holds rig-a)"), std::string::npos);
  EXPECT_NE(message({"20261211T100200Z-head", "../rig-a"}).find("not a path"), std::string::npos);
  options_.annotation_root = options_.session_root.parent_path() / "annotations";
  JobRunner annotated(options_);
  EXPECT_NE(annotated.StartReconstruction({"20261211T100200Z-head", "rig-a", true}).status().message().find("has no annotations in"),
            std::string::npos);
  JobRunnerOptions no_exe = options_;
  no_exe.reconstruct_executable = options_.session_root / "no-such-exe";
  JobRunner without(no_exe);
  EXPECT_NE(without.StartReconstruction({"20261211T100200Z-head", ""}).status().message().find("is not an executable"), std::string::npos);
  EXPECT_TRUE(jobs.List().jobs.empty());
}

// hair-reconstruct stood in for by a shell script that prints the protocol.
fs::path StandIn(const fs::path& dir, const std::string& body) {
  const fs::path exe = dir / "hair-reconstruct";
  EXPECT_TRUE(WriteFileAtomic(exe, "#!/bin/sh\n" + body).ok());
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

TEST_F(JobRunnerTest, CalibrateAndReconstructJobsShareOneQueue) {
  const fs::path release = dir_.path() / "release";
  options_.reconstruct_executable = StandIn(
      dir_.path(),
      "echo \"$*\" >&2\n"
      "echo '{\"event\":\"stage\",\"stage\":\"fuse\",\"index\":1,\"count\":2,\"state\":\"running\"}'\n"
      "while [ ! -e " +
          release.string() +
          " ]; do sleep 0.01; done\n"
          "echo \"{\\\"event\\\":\\\"done\\\",\\\"out\\\":\\\"$5\\\",\\\"summary\\\":\\\"$5/summary.json\\\",\\\"reused\\\":[\\\"fuse\\\"]}\"\n");
  options_.reconstruction_root = dir_.path() / "reconstructions";
  options_.reconstruct_args = {"--no-render"};
  ASSERT_TRUE(WriteRigIntoStore(options_.calibration_root / "rig-a.yaml", OneStationRig()).ok());
  std::atomic<int> calibrations{0};
  JobRunner jobs(options_, [&](const std::vector<fs::path>&, const JobReporter&) -> Result<RigCalibrationOutput> {
    ++calibrations;
    return RigCalibrationOutput{OneStationRig(), "done"};
  });
  auto recon = jobs.StartReconstruction({"20261211T100200Z-head", ""});
  ASSERT_TRUE(recon.ok()) << recon.status().ToString();
  EXPECT_EQ(recon->job_id.rfind("reconstruct-", 0), 0u);
  net::JobProgress p;
  for (int i = 0; i < 500 && p.stage != "fuse"; ++i, std::this_thread::sleep_for(std::chrono::milliseconds(10))) p = *jobs.Progress(recon->job_id);
  EXPECT_EQ(p.state, net::JobState::kRunning);
  EXPECT_EQ(p.stage, "fuse");
  EXPECT_EQ(p.message, "stage 1 of 2, running");
  auto calib = jobs.StartCalibration(Request("after"), kWall);
  ASSERT_TRUE(calib.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(jobs.Progress(calib->job_id)->state, net::JobState::kQueued) << "the calibration waits for the reconstruction";
  EXPECT_EQ(calibrations, 0);
  ASSERT_TRUE(WriteFileAtomic(release, "").ok());
  p = WaitFinished(jobs, recon->job_id);
  EXPECT_EQ(p.state, net::JobState::kSucceeded) << p.message;
  const fs::path out = fs::absolute(options_.reconstruction_root / "20261211T100200Z-head");
  EXPECT_EQ(p.result_path, out.string());
  EXPECT_NE(p.message.find("reused fuse; summary " + (out / "summary.json").string()), std::string::npos) << p.message;
  EXPECT_EQ(WaitFinished(jobs, calib->job_id).state, net::JobState::kSucceeded);
  EXPECT_EQ(calibrations, 1);
  // The child's arguments, in its log beside the output: the session, the newest rig, the output, --json, the extra ones.
  EXPECT_EQ(*ReadFileText(out.string() + ".log"), fs::absolute(options_.session_root / "20261211T100200Z-head").string() + " --calibration " +
                                                      fs::absolute(options_.calibration_root / "rig-a.yaml").string() + " --out " + out.string() +
                                                      " --json --no-render\n");
}

TEST_F(JobRunnerTest, AReconstructionThatFailsSaysItsStageAndWhy) {
  options_.reconstruct_executable =
      StandIn(dir_.path(),
              "echo '{\"event\":\"stage\",\"stage\":\"strands\",\"index\":2,\"count\":2,\"state\":\"running\"}'\n"
              "echo 'not the protocol'\n"
              "echo '{\"event\":\"error\",\"stage\":\"strands\",\"message\":\"station 2: the mask has no pixel set\"}'\nexit 1\n");
  options_.reconstruction_root = dir_.path() / "reconstructions";
  ASSERT_TRUE(WriteRigIntoStore(options_.calibration_root / "rig-a.yaml", OneStationRig()).ok());
  JobRunner jobs(options_);
  auto started = jobs.StartReconstruction({"20261211T100200Z-head", "rig-a"});
  ASSERT_TRUE(started.ok());
  net::JobProgress p = WaitFinished(jobs, started->job_id);
  EXPECT_EQ(p.state, net::JobState::kFailed);
  EXPECT_EQ(p.stage, "strands");
  EXPECT_EQ(p.message, "station 2: the mask has no pixel set");
}

TEST(RigInStore, TakesTheNamedRigOrTheNewest) {
  testing::ScopedTempDir dir("hair-rig-in-store");
  ASSERT_TRUE(WriteRigIntoStore(dir.path() / "rig-old.yaml", OneStationRig()).ok());
  ASSERT_TRUE(WriteRigIntoStore(dir.path() / "rig-new.yaml", OneStationRig()).ok());
  fs::last_write_time(dir.path() / "rig-old.yaml", fs::last_write_time(dir.path() / "rig-new.yaml") - std::chrono::hours(1));
  ASSERT_TRUE(WriteFileAtomic(dir.path() / ".rig-x.partial.yaml", "half\n").ok());
  EXPECT_EQ(*RigInStore(dir.path(), ""), dir.path() / "rig-new.yaml");
  EXPECT_EQ(*RigInStore(dir.path(), "rig-old"), dir.path() / "rig-old.yaml");
  EXPECT_EQ(*RigInStore(dir.path(), "rig-old.yaml"), dir.path() / "rig-old.yaml");
  EXPECT_FALSE(RigInStore(dir.path(), "rig-x.partial").ok()) << "a hidden temporary is not a rig";
}

TEST_F(JobRunnerTest, AFailedCalibrationIsAFailedJobThatSaysWhy) {
  JobRunner jobs(options_, [](const std::vector<fs::path>&, const JobReporter&) -> Result<RigCalibrationOutput> {
    return InvalidArgument("station 3: too few usable board views");
  });
  auto started = jobs.StartCalibration(Request("failed-rig"), kWall);
  ASSERT_TRUE(started.ok());
  net::JobProgress p = WaitFinished(jobs, started->job_id);
  EXPECT_EQ(p.state, net::JobState::kFailed);
  EXPECT_EQ(p.stage, "failed");
  EXPECT_EQ(p.message, "InvalidArgument: station 3: too few usable board views");
  EXPECT_FALSE(fs::exists(options_.calibration_root / "failed-rig.yaml"));
}

TEST_F(JobRunnerTest, ARigThatAppearedWhileTheJobRanIsNotReplaced) {
  const fs::path dest = options_.calibration_root / "raced.yaml";
  JobRunner jobs(options_, [&](const std::vector<fs::path>&, const JobReporter&) -> Result<RigCalibrationOutput> {
    fs::create_directories(dest.parent_path());
    EXPECT_TRUE(WriteFileAtomic(dest, "someone else's\n").ok());
    return RigCalibrationOutput{OneStationRig(), "done"};
  });
  auto started = jobs.StartCalibration(Request("raced"), kWall);
  ASSERT_TRUE(started.ok());
  net::JobProgress p = WaitFinished(jobs, started->job_id);
  EXPECT_EQ(p.state, net::JobState::kFailed);
  EXPECT_NE(p.message.find("already exists"), std::string::npos) << p.message;
  EXPECT_EQ(*ReadFileText(dest), "someone else's\n");
}

TEST_F(JobRunnerTest, AnUnknownJobIsAnErrorThatSaysJobsDoNotOutliveARestart) {
  JobRunner jobs(options_);
  EXPECT_EQ(jobs.Progress("calibrate-9").status().message(), "no job 'calibrate-9' on this server (jobs do not outlive a server restart)");
  EXPECT_FALSE(jobs.Cancel("calibrate-9").ok());
}

TEST_F(JobRunnerTest, DestroyingTheRunnerCancelsAndJoinsARunningJob) {
  std::atomic<bool> stopped{false};
  {
    JobRunner jobs(options_, [&](const std::vector<fs::path>&, const JobReporter& report) -> Result<RigCalibrationOutput> {
      while (report("refining", 0.9)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      stopped = true;
      return Cancelled("cancelled");
    });
    auto started = jobs.StartCalibration(Request("never"), kWall);
    ASSERT_TRUE(started.ok());
    WaitRunning(jobs, started->job_id);
  }
  EXPECT_TRUE(stopped);
}

TEST(WriteRigIntoStore, WritesANewFileAndRefusesAnExistingOne) {
  testing::ScopedTempDir dir("hair-rig-store");
  const fs::path dest = dir.path() / "store" / "rig.yaml";
  ASSERT_TRUE(WriteRigIntoStore(dest, OneStationRig()).ok());
  auto first = ReadFileText(dest);
  ASSERT_TRUE(first.ok());
  RigCalibration other = OneStationRig();
  other.source = "another";
  Status again = WriteRigIntoStore(dest, other);
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(*ReadFileText(dest), *first);
}

}  // namespace
}  // namespace hair::service
