// The capture coordinator without sockets: commands for the live stations, results by capture
// id, and when a capture is due.
#include "server/service/capture_coordinator.h"

#include <gtest/gtest.h>

namespace hair::service {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kWall = 1'797'000'000'000'000'000;  // 2026-12-11, names the session

CaptureOptions Times(int capture_timeout_ms, int trigger_margin_ms) {
  CaptureOptions o;
  o.capture_timeout_ms = capture_timeout_ms;
  o.trigger_margin_ms = trigger_margin_ms;
  return o;
}

StationRegistry TwoStations() {
  StationRegistry r;
  for (int id : {1, 2}) {
    net::Hello h;
    h.station_id = id;
    h.hostname = "host-" + std::to_string(id);
    EXPECT_TRUE(r.Admit("peer-" + std::to_string(id), h, 0).admitted);
  }
  return r;
}

net::CaptureResult OkResult(const std::string& capture_id, int station, size_t blobs) {
  net::CaptureResult r;
  r.capture_id = capture_id;
  r.station_id = station;
  r.ok = true;
  net::BlobInfo rgb;
  rgb.name = "kinect_rgb";
  r.blobs.assign(blobs, rgb);
  return r;
}

TEST(CaptureOptions, DefaultsAreValid) { EXPECT_TRUE(CaptureOptions{}.Validate().ok()); }

TEST(CaptureOptions, OutOfRangeTimesAreRefused) {
  CaptureOptions o;
  o.capture_timeout_ms = 499;
  EXPECT_NE(o.Validate().message().find("capture_timeout_ms"), std::string::npos);
  o = {};
  o.trigger_margin_ms = 5;
  EXPECT_NE(o.Validate().message().find("trigger_margin_ms must be 10..10000"), std::string::npos);
}

TEST(CaptureCoordinator, OneCommandPerLiveStationWithOneTriggerTime) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c(Times(15000, 300));
  net::CaptureRequest req{"head", net::CaptureKind::kUnspecified, 0, true};
  auto s = c.Start(req, reg, "op", 42, 1000 * kMs, kWall);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->commands.size(), 2u);
  for (const auto& cmd : s->commands) {
    EXPECT_EQ(cmd.peer, "peer-" + std::to_string(cmd.station_id));
    EXPECT_EQ(cmd.command.capture_id, s->capture_id);
    EXPECT_EQ(cmd.command.trigger_server_ns, 1300 * kMs);
    EXPECT_EQ(cmd.command.kind, net::CaptureKind::kHair) << "unspecified is a hair capture";
    EXPECT_EQ(cmd.command.depth_frames, 8u) << "0 frames asks for the default";
    EXPECT_TRUE(cmd.command.dslr);
    EXPECT_EQ(cmd.command.label, "head");
  }
  EXPECT_EQ(s->capture_id.rfind("cap-", 0), 0u);
  EXPECT_EQ(c.pending(), 1u);
}

TEST(CaptureCoordinator, NoLabelABadLabelAndNoStationAreTheOperatorsAnswer) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c;
  EXPECT_EQ(c.Start({}, reg, "op", 1, 0, kWall).status().message(), "capture needs a --label");
  EXPECT_FALSE(c.Start({"a/b"}, reg, "op", 1, 0, kWall).ok());
  auto none = c.Start({"head"}, StationRegistry(), "op", 1, 0, kWall);
  EXPECT_NE(none.status().message().find("no station is connected"), std::string::npos);
  EXPECT_EQ(c.pending(), 0u);
}

TEST(CaptureCoordinator, DueWhenEveryStationAnswered) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c;
  auto s = c.Start({"head"}, reg, "op", 7, 0, kWall);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE(c.AddResult(1, OkResult(s->capture_id, 1, 1), {"png-bytes"}, 100).ok());
  EXPECT_TRUE(c.TakeDue(400 * kMs).empty());
  net::CaptureResult failed = OkResult(s->capture_id, 2, 0);
  failed.ok = false;
  failed.error = "camera unplugged";
  ASSERT_TRUE(c.AddResult(2, failed, {}, 50).ok());
  auto due = c.TakeDue(401 * kMs);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].operator_peer, "op");
  EXPECT_EQ(due[0].operator_message, 7u);
  ASSERT_EQ(due[0].results.count(1), 1u);
  EXPECT_EQ(due[0].results.at(1).wire_bytes, 100u + 9u) << "the envelope and its blob";
  EXPECT_EQ(due[0].missing.at(2), "the station failed: camera unplugged");
  EXPECT_EQ(c.pending(), 0u);
}

// A station whose node came back on a new connection gets again the commands it has not answered.
TEST(CaptureCoordinator, TheUnansweredCommandsOfAStationGoAgainToItsNewPeer) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c(Times(15000, 300));
  auto first = c.Start({"head"}, reg, "op", 7, 1000 * kMs, kWall);
  auto second = c.Start({"back"}, reg, "op", 8, 1100 * kMs, kWall);
  ASSERT_TRUE(first.ok() && second.ok());
  ASSERT_TRUE(c.AddResult(2, OkResult(first->capture_id, 2, 1), {"png"}, 10).ok());
  auto again = c.Unanswered(2, "peer-2-new");
  ASSERT_EQ(again.size(), 1u) << "station 2 answered the first capture";
  EXPECT_EQ(again[0].station_id, 2);
  EXPECT_EQ(again[0].peer, "peer-2-new");
  EXPECT_EQ(again[0].command.capture_id, second->capture_id);
  EXPECT_EQ(again[0].command.trigger_server_ns, 1400 * kMs);
  EXPECT_EQ(again[0].command.label, "back");
  auto both = c.Unanswered(1, "peer-1-new");
  ASSERT_EQ(both.size(), 2u);
  EXPECT_EQ(both[0].command.capture_id, first->capture_id);
  EXPECT_EQ(both[1].command.capture_id, second->capture_id);
  EXPECT_TRUE(c.Unanswered(3, "peer-3").empty()) << "station 3 was never asked";
  // Past the deadlines both captures leave, and nothing is owed.
  EXPECT_EQ(c.TakeDue(20000 * kMs).size(), 2u);
  EXPECT_TRUE(c.Unanswered(1, "peer-1-new").empty());
}

TEST(CaptureCoordinator, ABlobCountMismatchMakesTheStationMissing) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c;
  auto s = c.Start({"head"}, reg, "op", 7, 0, kWall);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE(c.AddResult(1, OkResult(s->capture_id, 1, 3), {"only one"}, 10).ok());
  ASSERT_TRUE(c.AddResult(2, OkResult(s->capture_id, 2, 0), {}, 10).ok());
  auto due = c.TakeDue(1);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].missing.at(1), "its result announced 3 blobs and carried 1");
  EXPECT_EQ(due[0].results.count(2), 1u);
}

TEST(CaptureCoordinator, AfterTheDeadlineSilentStationsAreMissingWithTheTimeout) {
  StationRegistry reg = TwoStations();
  CaptureCoordinator c(Times(2000, 100));
  auto s = c.Start({"head"}, reg, "op", 7, 0, kWall);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE(c.AddResult(1, OkResult(s->capture_id, 1, 0), {}, 10).ok());
  EXPECT_TRUE(c.TakeDue(2100 * kMs).empty()) << "T + timeout is the deadline itself";
  auto due = c.TakeDue(2101 * kMs);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].missing.at(2), "no result within 2000 ms");
}

TEST(CaptureCoordinator, ExpectedStationsThatAreAbsentAreMissingWithTheReason) {
  StationRegistry reg = TwoStations();
  ASSERT_EQ(reg.MarkSilentLost(10'000 * kMs).size(), 2u);
  ASSERT_NE(reg.Touch("peer-1", 10'000 * kMs), nullptr);
  CaptureCoordinator c({.expected_stations = {1, 2, 3}});
  auto s = c.Start({"head"}, reg, "op", 7, 10'000 * kMs, kWall);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->commands.size(), 1u) << "only the live station is asked";
  ASSERT_TRUE(c.AddResult(1, OkResult(s->capture_id, 1, 0), {}, 10).ok());
  auto due = c.TakeDue(10'000 * kMs);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].missing.at(2), "lost (no heartbeat)");
  EXPECT_EQ(due[0].missing.at(3), "never connected");
}

TEST(CaptureCoordinator, WithoutExpectedStationsALostStationThatRegisteredIsMissing) {
  StationRegistry reg = TwoStations();
  ASSERT_EQ(reg.MarkSilentLost(10'000 * kMs).size(), 2u);
  ASSERT_NE(reg.Touch("peer-1", 10'000 * kMs), nullptr);
  CaptureCoordinator c(CaptureOptions{});
  auto s = c.Start({"head"}, reg, "op", 7, 10'000 * kMs, kWall);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->commands.size(), 1u);
  ASSERT_TRUE(c.AddResult(1, OkResult(s->capture_id, 1, 0), {}, 10).ok());
  auto due = c.TakeDue(10'000 * kMs);
  ASSERT_EQ(due.size(), 1u);
  ASSERT_EQ(due[0].missing.count(2), 1u) << "a lost station of the rig makes the session partial";
  EXPECT_EQ(due[0].missing.at(2), "lost (no heartbeat)");
}

TEST(CaptureCoordinator, AResultForAnUnknownCaptureIsAnErrorToLog) {
  CaptureCoordinator c;
  Status st = c.AddResult(3, OkResult("cap-nope", 3, 0), {}, 0);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("unknown or finished capture 'cap-nope'"), std::string::npos);
}

}  // namespace
}  // namespace hair::service
