// The station registry with made-up clock readings: hello, duplicates, lost and resumed, the status table.
#include "server/service/station_registry.h"

#include <gtest/gtest.h>

namespace hair::service {
namespace {

constexpr int64_t kMs = 1'000'000;

net::Hello HelloFrom(int id, const std::string& host) {
  net::Hello h;
  h.station_id = id;
  h.hostname = host;
  h.devices.push_back({net::DeviceKind::kDepth, "sim", "hairsim://1", "SIM-1", "Sim Kinect", {}});
  return h;
}

TEST(StationRegistryOptions, DefaultsAreValid) { EXPECT_TRUE(StationRegistryOptions{}.Validate().ok()); }

TEST(StationRegistryOptions, ATimeoutUnder100MsIsRefused) {
  StationRegistryOptions o;
  o.heartbeat_timeout_ms = 99;
  EXPECT_NE(o.Validate().message().find("at least 100"), std::string::npos);
}

TEST(StationRegistry, AHelloRegistersAndTheStatusListsIt) {
  StationRegistry r;
  Admission a = r.Admit("peer-1", HelloFrom(1, "left"), 1000 * kMs);
  EXPECT_TRUE(a.admitted);
  EXPECT_FALSE(a.resumed);
  net::Heartbeat beat;
  beat.state = net::StationState::kStreaming;
  beat.fps = 30;
  beat.clock_offset_ms = 1.5;
  beat.frames_dropped = 2;
  ASSERT_NE(r.Touch("peer-1", 1500 * kMs), nullptr);
  r.RecordHeartbeat(1, beat);
  net::ListStationsReply s = r.Status(1750 * kMs);
  ASSERT_EQ(s.stations.size(), 1u);
  EXPECT_EQ(s.stations[0].station_id, 1);
  EXPECT_EQ(s.stations[0].host, "left");
  EXPECT_EQ(s.stations[0].state, net::StationState::kStreaming);
  EXPECT_EQ(s.stations[0].fps, 30);
  EXPECT_EQ(s.stations[0].clock_offset_ms, 1.5);
  EXPECT_EQ(s.stations[0].frames_dropped, 2u);
  EXPECT_EQ(s.stations[0].devices.size(), 1u);
  EXPECT_EQ(s.stations[0].last_heartbeat_server_ns, 1500 * kMs);
  EXPECT_DOUBLE_EQ(s.stations[0].last_heartbeat_age_ms, 250);
}

TEST(StationRegistry, AnEmptyRegistryIsStillAnAnswer) { EXPECT_TRUE(StationRegistry().Status(0).stations.empty()); }

TEST(StationRegistry, StationIdZeroIsMalformed) {
  StationRegistry r;
  Admission a = r.Admit("p", HelloFrom(0, "h"), 0);
  EXPECT_FALSE(a.admitted);
  EXPECT_EQ(a.reject.reason, net::RejectReason::kMalformed);
  EXPECT_TRUE(r.Live().empty());
}

TEST(StationRegistry, ASecondLiveStationWithTheSameIdIsRefusedAndTheFirstKept) {
  StationRegistry r;
  ASSERT_TRUE(r.Admit("peer-a", HelloFrom(2, "first-host"), 0).admitted);
  Admission a = r.Admit("peer-b", HelloFrom(2, "second-host"), 10 * kMs);
  EXPECT_FALSE(a.admitted);
  EXPECT_EQ(a.reject.reason, net::RejectReason::kDuplicateStation);
  EXPECT_NE(a.reject.message.find("already connected from first-host"), std::string::npos) << a.reject.message;
  EXPECT_NE(a.reject.message.find("another --station"), std::string::npos) << a.reject.message;
  EXPECT_EQ(r.Find(2)->peer, "peer-a");
}

// A cut link: the node's socket reconnects, so its hello comes from a new peer while the server
// still holds the old connection as live. The same process (the same instance) takes the station
// over; another process (another instance, or none sent) is still refused.
TEST(StationRegistry, TheLiveStationsOwnProcessOnANewConnectionTakesItOver) {
  StationRegistry r;
  net::Hello h = HelloFrom(3, "st3");
  h.instance = 0x1234'5678'9abc'def0;
  ASSERT_TRUE(r.Admit("old-peer", h, 0).admitted);
  net::Hello other = h;
  other.instance = 0x1111;
  EXPECT_FALSE(r.Admit("third-peer", other, 5 * kMs).admitted);
  other.instance = 0;
  EXPECT_FALSE(r.Admit("third-peer", other, 6 * kMs).admitted);
  Admission a = r.Admit("new-peer", h, 10 * kMs);
  EXPECT_TRUE(a.admitted);
  EXPECT_TRUE(a.resumed);
  EXPECT_TRUE(a.handed_over);
  EXPECT_EQ(r.Find(3)->peer, "new-peer");
  EXPECT_EQ(r.Touch("old-peer", 20 * kMs), nullptr) << "the replaced connection is no longer the station";
  ASSERT_NE(r.Touch("new-peer", 20 * kMs), nullptr);
  // Two nodes that both leave the instance out are two processes: never a takeover.
  StationRegistry q;
  ASSERT_TRUE(q.Admit("a", HelloFrom(1, "h"), 0).admitted);
  EXPECT_FALSE(q.Admit("b", HelloFrom(1, "h"), kMs).admitted);
}

TEST(StationRegistry, TheSamePeerSayingHelloAgainResumes) {
  StationRegistry r;
  ASSERT_TRUE(r.Admit("peer-a", HelloFrom(2, "h"), 0).admitted);
  Admission a = r.Admit("peer-a", HelloFrom(2, "h"), 5 * kMs);
  EXPECT_TRUE(a.admitted);
  EXPECT_TRUE(a.resumed);
}

TEST(StationRegistry, SilencePastTheTimeoutIsLostOnceAndALostStationCanBeReplaced) {
  StationRegistry r({.heartbeat_timeout_ms = 3000});
  ASSERT_TRUE(r.Admit("peer-a", HelloFrom(4, "old"), 0).admitted);
  EXPECT_TRUE(r.MarkSilentLost(3000 * kMs).empty()) << "exactly the timeout is not yet lost";
  EXPECT_EQ(r.MarkSilentLost(3001 * kMs), std::vector<int>{4});
  EXPECT_TRUE(r.MarkSilentLost(9000 * kMs).empty()) << "a lost station is reported once";
  EXPECT_TRUE(r.Live().empty());
  EXPECT_EQ(r.AbsenceReason(4), "lost (no heartbeat)");
  EXPECT_EQ(r.AbsenceReason(7), "never connected");
  EXPECT_EQ(r.Status(9000 * kMs).stations[0].state, net::StationState::kLost);
  Admission a = r.Admit("peer-b", HelloFrom(4, "new"), 9100 * kMs);
  EXPECT_TRUE(a.admitted);
  EXPECT_TRUE(a.resumed);
  EXPECT_EQ(r.Find(4)->peer, "peer-b");
  EXPECT_EQ(r.Live(), std::vector<int>{4});
}

TEST(StationRegistry, AnyMessageBringsALostStationBack) {
  StationRegistry r;
  ASSERT_TRUE(r.Admit("peer-a", HelloFrom(1, "h"), 0).admitted);
  ASSERT_EQ(r.MarkSilentLost(5000 * kMs).size(), 1u);
  bool came_back = false;
  const RegisteredStation* s = r.Touch("peer-a", 5100 * kMs, &came_back);
  ASSERT_NE(s, nullptr);
  EXPECT_TRUE(came_back);
  EXPECT_FALSE(s->lost);
  EXPECT_EQ(s->last_seen_ns, 5100 * kMs);
  r.Touch("peer-a", 5200 * kMs, &came_back);
  EXPECT_FALSE(came_back);
  EXPECT_EQ(r.Touch("stranger", 0), nullptr);
}

}  // namespace
}  // namespace hair::service
