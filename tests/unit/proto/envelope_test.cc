// Round trips of the wire messages, and the manifest JSON checked against the proto schema.
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "common/io/session_store.h"
#include "hair/v1/envelope.pb.h"
#include "hair/v1/manifest.pb.h"

namespace hair {
namespace {

template <typename T>
T RoundTrip(const T& in) {
  std::string bytes;
  EXPECT_TRUE(in.SerializeToString(&bytes));
  T out;
  EXPECT_TRUE(out.ParseFromString(bytes));
  return out;
}

TEST(Envelope, HelloRoundTripKeepsVersionAndDevices) {
  v1::Envelope e;
  e.set_version(v1::PROTOCOL_VERSION_1);
  e.set_message_id(42);
  auto* h = e.mutable_hello();
  h->set_station_id(3);
  h->set_software_version("0.1.0");
  auto* d = h->add_devices();
  d->set_kind(v1::DEVICE_KIND_DEPTH);
  d->set_serial("A00362A11234");
  d->mutable_factory_intrinsics()->set_fx(580.0);
  d->mutable_factory_intrinsics()->add_distortion(0.04);
  v1::Envelope back = RoundTrip(e);
  EXPECT_EQ(back.version(), v1::PROTOCOL_VERSION_1);
  EXPECT_EQ(back.message_id(), 42u);
  ASSERT_EQ(back.payload_case(), v1::Envelope::kHello);
  EXPECT_EQ(back.hello().station_id(), 3u);
  ASSERT_EQ(back.hello().devices_size(), 1);
  EXPECT_EQ(back.hello().devices(0).serial(), "A00362A11234");
  EXPECT_DOUBLE_EQ(back.hello().devices(0).factory_intrinsics().fx(), 580.0);
  EXPECT_DOUBLE_EQ(back.hello().devices(0).factory_intrinsics().distortion(0), 0.04);
}

TEST(Envelope, CaptureCommandAndResultRoundTrip) {
  v1::Envelope cmd;
  cmd.set_version(v1::PROTOCOL_VERSION_1);
  auto* c = cmd.mutable_capture_command();
  c->set_capture_id("cap-7");
  c->set_kind(v1::CAPTURE_KIND_CALIBRATION);
  c->set_trigger_server_ns(1234567890123LL);
  c->set_depth_frames(8);
  c->set_dslr(true);
  v1::Envelope back = RoundTrip(cmd);
  ASSERT_EQ(back.payload_case(), v1::Envelope::kCaptureCommand);
  EXPECT_EQ(back.capture_command().trigger_server_ns(), 1234567890123LL);
  EXPECT_EQ(back.capture_command().kind(), v1::CAPTURE_KIND_CALIBRATION);

  v1::Envelope res;
  auto* r = res.mutable_capture_result();
  r->set_capture_id("cap-7");
  r->set_station_id(2);
  auto* f = r->add_frames();
  f->set_kind(v1::DEVICE_KIND_DEPTH);
  f->set_skew_ns(4100000);
  auto* b = r->add_blobs();
  b->set_name("depth");
  b->set_depth_codec(v1::DEPTH_CODEC_PNG16);
  b->set_size_bytes(250000);
  (*r->mutable_dslr_settings())["iso"] = "200";
  v1::Envelope rb = RoundTrip(res);
  ASSERT_EQ(rb.payload_case(), v1::Envelope::kCaptureResult);
  EXPECT_EQ(rb.capture_result().frames(0).skew_ns(), 4100000);
  EXPECT_EQ(rb.capture_result().blobs(0).depth_codec(), v1::DEPTH_CODEC_PNG16);
  EXPECT_EQ(rb.capture_result().dslr_settings().at("iso"), "200");
}

TEST(Envelope, ClockAndOperatorMessagesRoundTrip) {
  v1::Envelope pong;
  auto* p = pong.mutable_clock_pong();
  p->set_sequence(9);
  p->set_t1_node_ns(100);
  p->set_t2_server_ns(250);
  p->set_t3_server_ns(260);
  v1::Envelope pb = RoundTrip(pong);
  EXPECT_EQ(pb.clock_pong().t3_server_ns(), 260);

  v1::Envelope job;
  auto* j = job.mutable_job_progress();
  j->set_job_id("job-1");
  j->set_state(v1::JOB_STATE_RUNNING);
  j->set_fraction(0.25);
  j->set_stage("fusion");
  v1::Envelope jb = RoundTrip(job);
  EXPECT_EQ(jb.job_progress().state(), v1::JOB_STATE_RUNNING);
  EXPECT_DOUBLE_EQ(jb.job_progress().fraction(), 0.25);

  v1::Envelope rej;
  rej.mutable_reject()->set_reason(v1::Reject::REASON_VERSION_MISMATCH);
  rej.mutable_reject()->set_message("station speaks protocol 2, server speaks 1");
  EXPECT_EQ(RoundTrip(rej).reject().reason(), v1::Reject::REASON_VERSION_MISMATCH);
}

TEST(Envelope, MissingVersionIsDetectable) {
  // A peer that never set the version reads as UNSPECIFIED, which the services refuse.
  v1::Envelope e;
  e.mutable_heartbeat()->set_station_id(1);
  EXPECT_EQ(RoundTrip(e).version(), v1::PROTOCOL_VERSION_UNSPECIFIED);
}

TEST(Envelope, GarbageDoesNotParseAsAnEnvelope) {
  v1::Envelope e;
  EXPECT_FALSE(e.ParseFromString(std::string("\xff\xff\xff\xff\xff\xff", 6)));
}

TEST(Manifest, SessionStoreJsonMatchesTheProtoSchema) {
  SessionManifest m;
  m.capture_id = "cap-1";
  m.kind = "CAPTURE_KIND_CALIBRATION";
  m.label = "board-3";
  m.created_utc = "2026-12-13T18:00:00.000Z";
  m.software_version = "0.1.0";
  m.partial = true;
  ManifestStation s;
  s.station_id = 2;
  s.present = false;
  s.missing_reason = "timed out after 5 s";
  m.stations.push_back(s);
  m.files.push_back({"station-1/depth.png", 1234, "ab"});
  v1::SessionManifest proto;
  google::protobuf::util::JsonParseOptions opts;
  opts.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(ManifestToJson(m), &proto, opts);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(proto.kind(), v1::CAPTURE_KIND_CALIBRATION);
  EXPECT_TRUE(proto.partial());
  ASSERT_EQ(proto.stations_size(), 1);
  EXPECT_EQ(proto.stations(0).missing_reason(), "timed out after 5 s");
  EXPECT_EQ(proto.files(0).size_bytes(), 1234u);
}

}  // namespace
}  // namespace hair
