// The session writer on a temp folder: the session on disk and the operator's reply, from plain
// results and blobs; partial sessions; depth in another unit converted; bad depth refused per station.
#include "server/service/capture_session.h"

#include <gtest/gtest.h>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/geometry/depth.h"
#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "tests/support/test_data.h"

namespace hair::service {
namespace {

constexpr int64_t kWall = 1'797'000'000'000'000'000;

std::string AsString(const std::vector<uint8_t>& b) { return {b.begin(), b.end()}; }

StationRegistry Registry(std::initializer_list<int> ids) {
  StationRegistry r;
  for (int id : ids) {
    net::Hello h;
    h.station_id = id;
    h.hostname = "host-" + std::to_string(id);
    const Intrinsics kinect{640, 480, 575.8, 575.8, 319.5, 239.5, {0, 0, 0, 0, 0}};
    h.devices.push_back({net::DeviceKind::kDepth, "sim", "hairsim://x", "SN" + std::to_string(id), "Sim Kinect", kinect});
    EXPECT_TRUE(r.Admit("peer-" + std::to_string(id), h, 0).admitted);
    net::Heartbeat beat;
    beat.clock_offset_ms = 0.25 * id;
    r.RecordHeartbeat(id, beat);
  }
  return r;
}

// A 4x3 depth frame whose pixel (u, v) reads 1000 + 10 u + v in unit_m.
DepthImage Depth(double unit_m) {
  DepthImage d(4, 3, unit_m);
  for (int v = 0; v < 3; ++v)
    for (int u = 0; u < 4; ++u) d.at(u, v) = uint16_t(1000 + 10 * u + v);
  return d;
}

StationResult DepthResult(const std::string& capture_id, int id, double unit_m, net::DepthCodec codec = net::DepthCodec::kHairLossless) {
  StationResult r;
  r.result.capture_id = capture_id;
  r.result.station_id = id;
  r.result.ok = true;
  r.result.depth_unit_m = unit_m;
  r.result.max_skew_ns = 4'000'000;
  r.result.frames = {{net::DeviceKind::kDepth, 1'000'000, 7'000'000'000, 3'000'000}, {net::DeviceKind::kDepth, 1'033'333, 7'033'333'000, 4'000'000}};
  net::BlobInfo depth;
  depth.name = "depth";
  depth.depth_codec = codec;
  net::BlobInfo dslr, thermal;
  dslr.name = "dslr";
  thermal.name = "thermal";
  r.result.blobs = {depth, dslr, thermal};
  r.blobs = {AsString(EncodeDepthLossless(Depth(unit_m))), "jpeg bytes", "??"};
  r.wire_bytes = 1000;
  return r;
}

PendingCapture Capture(std::initializer_list<int> asked) {
  PendingCapture c;
  c.id = "cap-test-1";
  c.request = {"head", net::CaptureKind::kCalibration, 8, true};
  c.wall_ns = kWall;
  for (int id : asked) c.commands[id] = {};
  return c;
}

TEST(WriteCaptureSession, AFullSessionOnDiskAndTheReplyWithSkews) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({1, 2});
  for (int id : {1, 2}) c.results[id] = DepthResult(c.id, id, kSessionDepthUnitM);
  auto w = WriteCaptureSession(dir.path(), c, Registry({1, 2}));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_EQ(w->reply.capture_id, "cap-test-1");
  EXPECT_FALSE(w->reply.partial);
  EXPECT_EQ(w->reply.wire_bytes, 2000u);
  EXPECT_EQ(w->reply.session_path, std::filesystem::absolute(w->dir).string());
  ASSERT_EQ(w->reply.skews.size(), 2u);
  EXPECT_TRUE(w->reply.skews[0].present);
  EXPECT_DOUBLE_EQ(w->reply.skews[0].max_skew_ms, 4.0);
  ASSERT_EQ(w->warnings.size(), 2u) << "one unknown blob per station";
  EXPECT_NE(w->warnings[0].find("unknown blob 'thermal'"), std::string::npos);

  auto verify = VerifySession(w->dir);
  ASSERT_TRUE(verify.ok());
  EXPECT_TRUE(verify->ok()) << verify->BriefReport();
  auto m = ReadManifest(w->dir);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(m->IsCalibration());
  EXPECT_EQ(m->label, "head");
  EXPECT_EQ(m->capture_id, "cap-test-1");
  EXPECT_DOUBLE_EQ(m->depth_unit_m, kSessionDepthUnitM);
  ASSERT_NE(m->Station(2), nullptr);
  EXPECT_EQ(m->Station(2)->depth_frames, 2);
  EXPECT_DOUBLE_EQ(m->Station(2)->clock_offset_ms, 0.5);
  EXPECT_EQ(m->Station(2)->frame_skews_ms, (std::vector<double>{3.0, 4.0}));
  EXPECT_EQ(m->Station(2)->frame_device_timestamps_us, (std::vector<uint64_t>{1'000'000, 1'033'333}));
  EXPECT_EQ(m->Station(2)->frame_server_times_ns, (std::vector<int64_t>{7'000'000'000, 7'033'333'000}));
  const auto sd = w->dir / StationFolder(2);
  auto png = ReadFileBytes(sd / "depth.png");
  ASSERT_TRUE(png.ok()) << png.status().ToString();
  auto depth = DecodeDepthPng(*png, kSessionDepthUnitM);
  ASSERT_TRUE(depth.ok()) << depth.status().ToString();
  EXPECT_EQ(depth->data, Depth(kSessionDepthUnitM).data);
  auto jpeg = ReadFileText(sd / "dslr.jpg");
  ASSERT_TRUE(jpeg.ok());
  EXPECT_EQ(*jpeg, "jpeg bytes") << "the DSLR's own bytes, untouched";
  auto json = ReadFileText(sd / "device.json");
  ASSERT_TRUE(json.ok());
  auto devices = StationDevicesFromJson(*json, "device.json");
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();
  EXPECT_EQ(devices->hostname, "host-2");
  ASSERT_EQ(devices->devices.size(), 1u);
  EXPECT_EQ(devices->devices[0].serial, "SN2");
  EXPECT_EQ(devices->devices[0].kind, "depth");
  EXPECT_DOUBLE_EQ(devices->devices[0].factory_intrinsics.fx, 575.8);
  EXPECT_FALSE(std::filesystem::exists(w->dir / StationFolder(2) / "thermal.png"));
}

TEST(WriteCaptureSession, DepthInMillimetresIsStoredInQuarterMillimetres) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({1});
  c.results[1] = DepthResult(c.id, 1, 1e-3);
  auto w = WriteCaptureSession(dir.path(), c, Registry({1}));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  auto png = ReadFileBytes(w->dir / StationFolder(1) / "depth.png");
  ASSERT_TRUE(png.ok());
  auto depth = DecodeDepthPng(*png, kSessionDepthUnitM);
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(depth->at(3, 2), 4 * (1000 + 30 + 2)) << "1 mm is 4 quarter millimetres, exactly";
}

TEST(WriteCaptureSession, MissingStationsMakeAPartialSessionThatSaysWhy) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({1, 2});
  c.results[1] = DepthResult(c.id, 1, kSessionDepthUnitM);
  c.missing[2] = "no result within 15000 ms";
  c.missing[3] = "never connected";
  auto w = WriteCaptureSession(dir.path(), c, Registry({1, 2}));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_TRUE(w->reply.partial);
  ASSERT_EQ(w->reply.skews.size(), 3u);
  EXPECT_FALSE(w->reply.skews[1].present);
  EXPECT_EQ(w->reply.skews[1].error, "no result within 15000 ms");
  EXPECT_EQ(w->reply.skews[2].error, "never connected");
  auto m = ReadManifest(w->dir);
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->partial);
  EXPECT_EQ(m->Station(3)->missing_reason, "never connected");
  EXPECT_TRUE(m->Station(1)->present);
}

TEST(WriteCaptureSession, ABadDepthUnitOrCodecLeavesThatStationOutWithTheReason) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({1, 2, 3});
  c.results[1] = DepthResult(c.id, 1, 0.5);
  c.results[2] = DepthResult(c.id, 2, kSessionDepthUnitM, net::DepthCodec::kRaw16);
  c.results[3] = DepthResult(c.id, 3, kSessionDepthUnitM);
  c.results[3].blobs[0] = "not a depth stream";
  auto w = WriteCaptureSession(dir.path(), c, Registry({1, 2, 3}));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_TRUE(w->reply.partial);
  EXPECT_NE(w->reply.skews[0].error.find("units of 0.5"), std::string::npos) << w->reply.skews[0].error;
  EXPECT_NE(w->reply.skews[0].error.find("expected 1e-5..1e-2 m"), std::string::npos) << w->reply.skews[0].error;
  EXPECT_NE(w->reply.skews[1].error.find("unknown codec"), std::string::npos) << w->reply.skews[1].error;
  EXPECT_NE(w->reply.skews[2].error.find("station 3 depth"), std::string::npos) << w->reply.skews[2].error;
  auto verify = VerifySession(w->dir);
  ASSERT_TRUE(verify.ok());
  EXPECT_TRUE(verify->ok()) << "the stations left out do not break the session: " << verify->BriefReport();
}

TEST(WriteCaptureSession, AStationLeftOutLeavesNoFilesEvenWhenItsBadDepthCameAfterItsPhoto) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({1, 2});
  c.results[1] = DepthResult(c.id, 1, kSessionDepthUnitM);
  c.results[2] = DepthResult(c.id, 2, kSessionDepthUnitM);
  // Station 2's photo first, then a depth blob that does not decode.
  std::swap(c.results[2].result.blobs[0], c.results[2].result.blobs[1]);
  c.results[2].blobs[0] = "jpeg bytes";
  c.results[2].blobs[1] = "not a depth stream";
  auto w = WriteCaptureSession(dir.path(), c, Registry({1, 2}));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_TRUE(w->reply.skews[0].present);
  EXPECT_FALSE(w->reply.skews[1].present);
  EXPECT_NE(w->reply.skews[1].error.find("station 2 depth"), std::string::npos) << w->reply.skews[1].error;
  EXPECT_TRUE(std::filesystem::exists(w->dir / "station-1" / "dslr.jpg"));
  EXPECT_FALSE(std::filesystem::exists(w->dir / "station-2")) << "a station left out keeps no files: its photo without its depth is not a station's data";
  auto verify = VerifySession(w->dir);
  ASSERT_TRUE(verify.ok());
  EXPECT_TRUE(verify->ok()) << verify->BriefReport();
}

TEST(WriteCaptureSession, ABadLabelIsAnErrorAndLeavesNothing) {
  testing::ScopedTempDir dir("hair-capture-session");
  PendingCapture c = Capture({});
  c.request.label = "../escape";
  EXPECT_FALSE(WriteCaptureSession(dir.path(), c, Registry({})).ok());
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace hair::service
