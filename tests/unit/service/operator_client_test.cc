// hairctl's client against a real in-process server on loopback, and its reply handling (watch
// events, job progress lines) on made-up replies.
#include "server/service/operator_client.h"
#include "server/service/local_operator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "tests/unit/service/live_server.h"

namespace hair::service {
namespace {

OperatorClient ClientOf(const std::string& endpoint, int timeout_ms = 3000) {
  OperatorClientOptions o;
  o.endpoint = endpoint;
  o.insecure = true;
  o.timeout_ms = timeout_ms;
  return OperatorClient(o);
}

TEST(OperatorClientOptions, DefaultsAreValid) { EXPECT_TRUE(OperatorClientOptions{}.Validate().ok()); }

TEST(OperatorClient, StatusOfAServerWithNoStationsIsAnEmptyTable) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok()) << server.bound().ToString();
  auto r = ClientOf(server.operators()).ListStations();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->stations.empty());
  auto s = ClientOf(server.operators()).ListSessions();
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_TRUE(s->sessions.empty());
}

TEST(OperatorClient, AnErrorReplyIsTheServersOwnWords) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok());
  auto c = ClientOf(server.operators()).Capture({"head"});
  EXPECT_EQ(c.status().message(), "the server says: no station is connected; start hair-node on the station PCs");
  EXPECT_EQ(c.status().code(), StatusCode::kFailedPrecondition);
  auto j = ClientOf(server.operators()).JobStatus("calibrate-7");
  EXPECT_EQ(j.status().message(), "the server says: no job 'calibrate-7' on this server (jobs do not outlive a server restart)");
  EXPECT_EQ(j.status().code(), StatusCode::kNotFound) << "the reply carries the kind of failure over the socket";
  auto cal = ClientOf(server.operators()).Calibrate({{"../etc"}, ""});
  EXPECT_NE(cal.status().message().find("not a path"), std::string::npos) << cal.status().message();
  EXPECT_EQ(cal.status().code(), StatusCode::kInvalidArgument);
}

// The web console's client: the same OperatorClient, its requests handed to the server's
// operator API in-process; the answers are those the socket gets.
TEST(OperatorClient, InProcessTheServerAnswersAsOverItsSocket) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok());
  OperatorClient local({}, [&server](net::Payload p, int timeout_ms) { return server.server().AskLocal(std::move(p), timeout_ms); });
  auto r = local.ListStations();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->stations.empty());
  auto c = local.Capture({"head"});
  EXPECT_EQ(c.status().message(), ClientOf(server.operators()).Capture({"head"}).status().message());
  EXPECT_EQ(c.status().message(), "the server says: no station is connected; start hair-node on the station PCs");
}

TEST(OperatorClient, InProcessAStationsPreviewIsKeptForTheConsole) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok());
  HandStation station(server.stations());
  ASSERT_TRUE(station.Register(2, "left"));
  station.Send(net::Preview{2, net::DeviceKind::kDepth, 160, 120, 0}, {std::string_view("JPEGBYTES")});
  std::optional<StationPreview> p;
  for (int i = 0; i < 100 && !p; ++i, std::this_thread::sleep_for(std::chrono::milliseconds(20)))
    p = server.server().previews().Latest(2, net::DeviceKind::kDepth);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->jpeg, "JPEGBYTES");
  EXPECT_EQ(p->info.width, 160u);
  EXPECT_FALSE(server.server().previews().Latest(2, net::DeviceKind::kKinectRgb).has_value());
}

TEST(LocalOperatorQueue, NobodyServingIsUnavailableAndTheRequestIsWithdrawn) {
  LocalOperatorQueue q;
  auto r = q.Ask(net::ListStationsRequest{}, 20);
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(r.status().message().find("withdrawn before it was taken"), std::string::npos) << r.status().message();
  EXPECT_TRUE(q.Take().empty()) << "nobody waits for it: nothing may act on it";
}

TEST(LocalOperatorQueue, ARequestTakenButNotAnsweredInTimeSaysSoAndALateAnswerIsDropped) {
  LocalOperatorQueue q;
  std::vector<LocalOperatorQueue::Request> taken;
  std::thread server([&] {
    for (int i = 0; i < 200 && taken.empty(); ++i) {
      taken = q.Take();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  auto r = q.Ask(net::ListStationsRequest{}, 600);
  server.join();
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(r.status().message().find("taken and may still be carried out"), std::string::npos) << r.status().message();
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_TRUE(LocalOperatorQueue::IsLocalPeer(taken[0].peer));
  q.Answer(taken[0].peer, net::ListStationsReply{});  // nobody waits any more: no effect
  EXPECT_TRUE(q.Take().empty());
}

TEST(OperatorClient, NoServerWithinTheTimeoutNamesTheEndpointAndWhatToCheck) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = ClientOf("tcp://127.0.0.1:9", 300).ListStations();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message().rfind("no reply from tcp://127.0.0.1:9 within 0.30 s", 0), 0u) << r.status().message();
  EXPECT_NE(r.status().message().find("authorized_keys/operators"), std::string::npos);
  EXPECT_LT(s, 2.0) << "the timeout is what the operator asked for";
}

TEST(OperatorClient, WithoutKeysOrInsecureItSaysWhichFlagsToGive) {
  OperatorClientOptions o;
  OperatorClient client(o);
  EXPECT_NE(client.ListStations().status().message().find("no keys: give --key OPERATOR.key and --server-key SERVER.pub"), std::string::npos);
}

TEST(OperatorClient, FollowJobEndsOnAnError) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok());
  int answers = 0;
  auto r = FollowJob(
      ClientOf(server.operators()), "calibrate-1", false, true, [&](const net::JobProgress&) { ++answers; }, 10);
  EXPECT_NE(r.status().message().find("no job 'calibrate-1'"), std::string::npos);
  EXPECT_EQ(answers, 0);
}

RigLook Look(std::vector<std::pair<int, net::StationState>> stations, std::vector<std::string> sessions) {
  RigLook l;
  for (auto [id, state] : stations) {
    net::StationStatus s;
    s.station_id = id;
    s.state = state;
    s.host = "pc-" + std::to_string(id);
    l.stations.stations.push_back(s);
  }
  for (const auto& p : sessions) l.sessions.sessions.push_back({p, "/store/" + p, net::CaptureKind::kHair, p.ends_with("partial"), ""});
  return l;
}

std::vector<std::string> Texts(const std::vector<WatchEvent>& events) {
  std::vector<std::string> t;
  for (const auto& e : events) t.push_back(e.fields.value("text", ""));
  return t;
}

TEST(RigWatch, ReportsEachChangeOnce) {
  RigWatch watch("tcp://rig:5771");
  auto first = watch.Update(Look({{1, net::StationState::kStreaming}}, {"old"}));
  ASSERT_EQ(first.size(), 2u) << "the station, then watching; sessions already there are not news";
  EXPECT_EQ(first[0].name, "station");
  EXPECT_EQ(first[0].fields["state"], "streaming");
  EXPECT_EQ(first[1].name, "watching");
  EXPECT_EQ(first[1].fields["text"], "watching tcp://rig:5771: 1 stations, 1 sessions, 0 jobs");
  EXPECT_TRUE(watch.Update(Look({{1, net::StationState::kStreaming}}, {"old"})).empty()) << "nothing changed";

  auto lost = watch.Update(Look({{1, net::StationState::kLost}, {2, net::StationState::kStarting}}, {"old", "new-partial"}));
  ASSERT_EQ(lost.size(), 3u);
  EXPECT_EQ(lost[0].fields["was"], "streaming");
  EXPECT_EQ(lost[0].fields["state"], "LOST");
  EXPECT_EQ(lost[1].fields["station"], 2);
  EXPECT_EQ(lost[2].name, "session");
  EXPECT_EQ(lost[2].fields["text"], "new hair session /store/new-partial (PARTIAL)");
  EXPECT_TRUE(lost[2].fields["partial"].get<bool>());

  auto gone = watch.Update(Look({{2, net::StationState::kStarting}}, {"old", "new-partial"}));
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_EQ(gone[0].fields["text"], "station 1 left the registry");

  auto down = watch.Update(Status(StatusCode::kUnavailable, "no reply from tcp://rig:5771 within 3.00 s"));
  ASSERT_EQ(Texts(down), std::vector<std::string>{"server unreachable: no reply from tcp://rig:5771 within 3.00 s"});
  EXPECT_TRUE(watch.Update(Status(StatusCode::kUnavailable, "again")).empty()) << "unreachable is said once";
  auto back = watch.Update(Look({{2, net::StationState::kStarting}}, {"old", "new-partial"}));
  ASSERT_EQ(Texts(back), std::vector<std::string>{"server answers again at tcp://rig:5771"});
}

net::JobProgress Progress(const std::string& stage, double fraction, net::JobState state = net::JobState::kRunning) {
  net::JobProgress p;
  p.job_id = "calibrate-1";
  p.stage = stage;
  p.fraction = fraction;
  p.state = state;
  return p;
}

TEST(RigWatch, ReportsJobsQueuedMovingAndEnding) {
  RigWatch watch("tcp://rig:5771");
  auto job = [](const std::string& id, net::JobState state, const std::string& stage, double fraction, const std::string& message = "") {
    return net::JobProgress{id, state, stage, fraction, message, "/r/" + id};
  };
  RigLook look = Look({}, {});
  look.jobs.jobs = {job("calibrate-1", net::JobState::kSucceeded, "done", 1), job("reconstruct-2", net::JobState::kRunning, "fuse", 0.1)};
  auto first = watch.Update(look);
  ASSERT_EQ(Texts(first),
            (std::vector<std::string>{"job reconstruct-2 running  10% fuse", "watching tcp://rig:5771: 0 stations, 0 sessions, 2 jobs"}))
      << "a job that ended before the first look is not news";
  look.jobs.jobs.push_back(job("reconstruct-3", net::JobState::kQueued, "queued behind 1 job", 0));
  look.jobs.jobs[1].fraction = 0.15;
  EXPECT_EQ(Texts(watch.Update(look)), std::vector<std::string>{"job reconstruct-3 queued   0% queued behind 1 job"})
      << "half a tenth further is not news";
  look.jobs.jobs[1] = job("reconstruct-2", net::JobState::kRunning, "strands", 0.4, "view 2 of 4");
  EXPECT_EQ(Texts(watch.Update(look)), std::vector<std::string>{"job reconstruct-2 running  40% strands: view 2 of 4"});
  look.jobs.jobs[1] = job("reconstruct-2", net::JobState::kFailed, "strands", 0.4, "no hair pixels in station 2");
  look.jobs.jobs[2] = job("reconstruct-3", net::JobState::kRunning, "fuse", 0);
  auto ended = watch.Update(look);
  ASSERT_EQ(ended.size(), 2u);
  EXPECT_EQ(ended[0].fields["text"], "job reconstruct-2 failed  40% strands: no hair pixels in station 2");
  EXPECT_EQ(ended[0].fields["state"], "failed");
  EXPECT_EQ(ended[1].fields["stage"], "fuse");
  look.jobs.jobs[2] = job("reconstruct-3", net::JobState::kSucceeded, "done", 1);
  EXPECT_EQ(Texts(watch.Update(look)), std::vector<std::string>{"job reconstruct-3 succeeded 100% done: /r/reconstruct-3"});
}

TEST(JobProgressLines, FollowingShowsALinePerStageNotPerImage) {
  JobProgressLines lines(true);
  EXPECT_TRUE(lines.Shows(Progress("finding the boards", 0)));
  EXPECT_FALSE(lines.Shows(Progress("finding the boards", 0)));
  EXPECT_FALSE(lines.Shows(Progress("finding the boards (1 of 40 images)", 0.02)));
  EXPECT_FALSE(lines.Shows(Progress("finding the boards (2 of 40 images)", 0.04)));
  EXPECT_TRUE(lines.Shows(Progress("finding the boards (6 of 40 images)", 0.12))) << "a tenth further on";
  EXPECT_TRUE(lines.Shows(Progress("intrinsics", 0.84)));
  EXPECT_TRUE(lines.Shows(Progress("intrinsics", 0.84, net::JobState::kSucceeded))) << "the end is always shown";
}

TEST(JobProgressLines, FollowingShowsATenthFurtherWithinOneStage) {
  JobProgressLines lines(true);
  EXPECT_TRUE(lines.Shows(Progress("strands", 0.2)));
  EXPECT_FALSE(lines.Shows(Progress("strands", 0.25)));
  EXPECT_TRUE(lines.Shows(Progress("strands", 0.31)));
}

TEST(JobProgressLines, OneLookShowsEverything) {
  JobProgressLines lines(false);
  EXPECT_TRUE(lines.Shows(Progress("refining", 0.9)));
  EXPECT_TRUE(lines.Shows(Progress("refining", 0.9)));
}

}  // namespace
}  // namespace hair::service
