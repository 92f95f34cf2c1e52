// Every plain message survives the trip through hair.v1 and back, field for field; envelopes
// that carry nothing, or numbers this build does not know, are handled as the header says.
#include "common/net/convert.h"

#include <gtest/gtest.h>

namespace hair::net {
namespace {

Intrinsics SomeIntrinsics() {
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 580.5;
  k.fy = 581.25;
  k.cx = 319.5;
  k.cy = 241.0;
  k.distortion = {0.1, -0.2, 0.001, -0.002, 0.05};
  return k;
}

// One message of every payload kind, with every field away from its default.
std::vector<Message> EveryPayload() {
  DeviceDescription dev{DeviceKind::kDslr, "gphoto2", "usb:001,004", "SN42", "Canon 500D", SomeIntrinsics()};
  std::vector<Payload> p = {
      Hello{3, "station-3", "0.1.0", {dev, DeviceDescription{DeviceKind::kIr, "openni2", "hairsim://station/3", "", "IR", SomeIntrinsics()}}, 0xfeedface12345678},
      Welcome{3, "0.1.0", 1000},
      Reject{RejectReason::kDuplicateStation, "station 3 is already connected"},
      Heartbeat{
          2, StationState::kCapturing, 29.97, 60, 90, "no frame", 12, {UsbEvent{true, 0x045e, 0x02ae, "Kinect camera", 123456789}}, 1.25, -3.5, 0.4},
      ClockPing{4, 17, 987654321},
      ClockPong{17, 987654321, 1000000001, 1000000002},
      CaptureCommand{"cap-1", CaptureKind::kCalibration, 5000000000, 8, true, "calib-0"},
      CaptureResult{"cap-1",
                    1,
                    true,
                    "",
                    {FrameStamp{DeviceKind::kDepth, 333, 4999000000, 1000000}},
                    1000000,
                    0.25e-3,
                    {BlobInfo{"depth", "application/x-hair-depth", DepthCodec::kHairLossless, 640, 480, 12345, "ab"}},
                    {{"iso", "100"}, {"shutter", "1/125"}}},
      Preview{2, DeviceKind::kKinectRgb, 160, 120, 42},
      ListStationsRequest{},
      ListStationsReply{{StationStatus{1, "host-1", {dev}, StationState::kLost, 30, 0.5, 1.5, 77, 12.5, 3}}},
      CaptureRequest{"demo", CaptureKind::kHair, 8, true},
      CaptureReply{"cap-2", "/srv/sessions/x", true, {StationSkew{1, true, 2.5, ""}, StationSkew{2, false, 0, "no result"}}, 1 << 20, 1.75},
      ListSessionsRequest{},
      ListSessionsReply{
          {SessionInfo{"20261216T000000Z-demo", "/srv/sessions/20261216T000000Z-demo", CaptureKind::kCalibration, true, "2026-12-16T00:00:00Z"}}},
      CalibrateRequest{{"a", "b"}, "rig-1"},
      ReconstructRequest{"a", "rig-1.yaml"},
      JobStarted{"calibrate-3"},
      JobStatusRequest{"calibrate-3"},
      JobProgress{"calibrate-3", JobState::kRunning, "finding the boards", 0.4, "m", "/srv/calibrations/rig-1.yaml"},
      CancelJobRequest{"calibrate-3"},
      WatchRequest{},
      ErrorReply{"no such job", StatusCode::kNotFound},
      ListJobsRequest{},
      ListJobsReply{{JobProgress{"calibrate-3", JobState::kSucceeded, "done", 1, "m", "/r"},
                     JobProgress{"reconstruct-4", JobState::kQueued, "", 0, "", "/srv/reconstructions/x"}}},
  };
  std::vector<Message> out;
  uint64_t id = 1;
  for (auto& payload : p) out.push_back(Message{id++, id * 10, std::move(payload)});
  return out;
}

TEST(Convert, EveryPayloadRoundTripsThroughProtobuf) {
  const auto messages = EveryPayload();
  // Every alternative but monostate is covered once.
  ASSERT_EQ(messages.size() + 1, std::variant_size_v<Payload>);
  for (const Message& m : messages) {
    const v1::Envelope e = ToProto(m);
    // Through the bytes, as the wire carries it.
    v1::Envelope parsed;
    ASSERT_TRUE(parsed.ParseFromString(e.SerializeAsString()));
    auto back = FromProto(parsed);
    ASSERT_TRUE(back.ok()) << PayloadName(m.payload) << ": " << back.status().ToString();
    EXPECT_EQ(*back, m) << PayloadName(m.payload);
    // The payload name is the oneof field's own name.
    EXPECT_EQ(std::string(PayloadName(m.payload)), e.GetDescriptor()->FindFieldByNumber(e.payload_case())->name());
  }
}

TEST(Convert, AnEnvelopeWithoutPayloadIsAnError) {
  v1::Envelope e;
  e.set_message_id(5);
  auto m = FromProto(e);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(m.status().message().find("no payload"), std::string::npos);
}

TEST(Convert, UnknownEnumNumbersBecomeUnspecified) {
  v1::Envelope e;
  e.mutable_heartbeat()->set_station_id(1);
  e.mutable_heartbeat()->set_state(v1::StationState(99));  // a newer peer's state
  auto m = FromProto(e);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(std::get<Heartbeat>(m->payload).state, StationState::kUnspecified);
}

TEST(Convert, AStationIdPastTheIntRangeIsRefused) {
  v1::Envelope e;
  e.mutable_hello()->set_station_id(0xFFFFFFFFu);
  auto m = FromProto(e);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("hello: station id 4294967295"), std::string::npos) << m.status().message();
}

TEST(Convert, NamesOfTheEnums) {
  EXPECT_STREQ(DeviceKindName(DeviceKind::kKinectRgb), "kinect_rgb");
  EXPECT_STREQ(StationStateName(StationState::kLost), "LOST");
  EXPECT_STREQ(JobStateName(JobState::kCancelled), "cancelled");
  EXPECT_TRUE(IsFinished(JobState::kFailed));
  EXPECT_FALSE(IsFinished(JobState::kRunning));
}

}  // namespace
}  // namespace hair::net
