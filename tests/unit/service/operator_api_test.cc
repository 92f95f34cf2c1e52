// The operator API without sockets: each request kind to its handler, each answer a plain reply.
#include "server/service/operator_api.h"

#include <gtest/gtest.h>

#include "common/io/session_store.h"
#include "tests/support/test_data.h"

namespace hair::service {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kWall = 1'797'000'000'000'000'000;

class OperatorApiTest : public ::testing::Test {
 protected:
  OperatorOutcome Ask(net::Payload p) { return api_.Handle("op", net::Message{9, 0, std::move(p)}, 1000 * kMs, kWall); }
  std::string ErrorOf(const OperatorOutcome& o) {
    EXPECT_TRUE(o.reply.has_value());
    auto* e = o.reply ? std::get_if<net::ErrorReply>(&*o.reply) : nullptr;
    return e ? e->message : "(not an error reply)";
  }
  void Register(int id) {
    net::Hello h;
    h.station_id = id;
    h.hostname = "host-" + std::to_string(id);
    ASSERT_TRUE(registry_.Admit("peer-" + std::to_string(id), h, 900 * kMs).admitted);
  }

  static JobRunnerOptions JobOptions(const std::filesystem::path& root) {
    JobRunnerOptions o;
    o.session_root = root / "sessions";
    o.calibration_root = root / "calibrations";
    return o;
  }

  testing::ScopedTempDir dir_{"hair-operator-api"};
  StationRegistry registry_;
  CaptureCoordinator captures_{CaptureOptions{.session_root = dir_.path() / "sessions", .expected_stations = {}}};
  JobRunner jobs_{JobOptions(dir_.path())};
  OperatorApi api_{dir_.path() / "sessions", registry_, captures_, jobs_};
};

TEST_F(OperatorApiTest, ListStationsAnswersTheRegistrysTable) {
  auto empty = Ask(net::ListStationsRequest{});
  ASSERT_TRUE(empty.reply && std::holds_alternative<net::ListStationsReply>(*empty.reply));
  EXPECT_TRUE(std::get<net::ListStationsReply>(*empty.reply).stations.empty());
  Register(3);
  auto one = Ask(net::ListStationsRequest{});
  const auto& st = std::get<net::ListStationsReply>(*one.reply).stations;
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].station_id, 3);
  EXPECT_DOUBLE_EQ(st[0].last_heartbeat_age_ms, 100);
}

TEST_F(OperatorApiTest, ListSessionsNamesEachSessionWithItsKind) {
  auto w = SessionWriter::Begin(dir_.path() / "sessions", "20261211T100000Z-board");
  ASSERT_TRUE(w.ok());
  SessionManifest m;
  m.kind = "CAPTURE_KIND_CALIBRATION";
  m.partial = true;
  m.created_utc = "2026-12-11T10:00:00.000Z";
  ASSERT_TRUE(w->Commit(m).ok());
  auto out = Ask(net::ListSessionsRequest{});
  ASSERT_TRUE(out.reply && std::holds_alternative<net::ListSessionsReply>(*out.reply));
  const auto& s = std::get<net::ListSessionsReply>(*out.reply).sessions;
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].name, "20261211T100000Z-board");
  EXPECT_EQ(s[0].kind, net::CaptureKind::kCalibration);
  EXPECT_TRUE(s[0].partial);
  EXPECT_EQ(s[0].created_utc, "2026-12-11T10:00:00.000Z");
  EXPECT_TRUE(ListStoredSessions(dir_.path() / "no-store").sessions.empty()) << "no store is an empty list";
}

TEST_F(OperatorApiTest, ACaptureIsAnsweredLaterAndGivesTheStationsTheirCommands) {
  EXPECT_NE(ErrorOf(Ask(net::CaptureRequest{"head"})).find("no station is connected"), std::string::npos);
  EXPECT_EQ(ErrorOf(Ask(net::CaptureRequest{})), "capture needs a --label");
  Register(1);
  Register(2);
  auto out = Ask(net::CaptureRequest{"head", net::CaptureKind::kCalibration, 4, false});
  EXPECT_FALSE(out.reply.has_value());
  ASSERT_EQ(out.commands.size(), 2u);
  EXPECT_EQ(out.commands[1].peer, "peer-2");
  EXPECT_EQ(out.commands[1].command.kind, net::CaptureKind::kCalibration);
  EXPECT_EQ(out.commands[1].command.depth_frames, 4u);
  ASSERT_EQ(captures_.pending(), 1u);
  auto due = captures_.TakeDue(int64_t(1e15));
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].operator_peer, "op");
  EXPECT_EQ(due[0].operator_message, 9u) << "the reply goes to the request";
}

TEST_F(OperatorApiTest, JobRequestsAnswerWithTheJobRunnersErrors) {
  EXPECT_NE(ErrorOf(Ask(net::CalibrateRequest{})).find("at least one calibration session"), std::string::npos);
  EXPECT_NE(ErrorOf(Ask(net::JobStatusRequest{"calibrate-4"})).find("no job 'calibrate-4'"), std::string::npos);
  EXPECT_NE(ErrorOf(Ask(net::CancelJobRequest{"calibrate-4"})).find("no job 'calibrate-4'"), std::string::npos);
  EXPECT_NE(ErrorOf(Ask(net::ReconstructRequest{"s", "r"})).find("session 's' is not in the store"), std::string::npos);
  auto jobs = api_.Handle("op", net::Message{1, 0, net::ListJobsRequest{}}, 0, 0).reply;
  ASSERT_TRUE(jobs && std::holds_alternative<net::ListJobsReply>(*jobs));
  EXPECT_TRUE(std::get<net::ListJobsReply>(*jobs).jobs.empty()) << "no jobs is still an answer";
}

TEST_F(OperatorApiTest, OtherRequestsSayWhatThisServerServes) {
  EXPECT_EQ(ErrorOf(Ask(net::WatchRequest{})),
            "this server build does not run 'watch' requests yet; it serves list_stations, capture, list_sessions, calibrate, reconstruct, "
            "job_status, list_jobs and cancel_job");
  EXPECT_NE(ErrorOf(Ask(net::Hello{})).find("'hello'"), std::string::npos);
}

}  // namespace
}  // namespace hair::service
