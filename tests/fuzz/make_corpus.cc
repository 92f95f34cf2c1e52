// Writes the fuzz targets' seed corpora (tests/fuzz/corpus/<target>/): small inputs made by
// hair-rig's own writers, from the real Kinect frames and bunny scan in tests/data.
//   fuzz_corpus SOURCE_DIR OUT_DIR
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "common/net/convert.h"
#include "node/devices/jpeg_info.h"

namespace {

using namespace hair;
namespace fs = std::filesystem;

fs::path out_root;

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(out_root / target);
  std::ofstream(out_root / target / name, std::ios::binary) << bytes;
  std::printf("%s/%s: %zu bytes\n", target.c_str(), name.c_str(), bytes.size());
}
void Put(const std::string& target, const std::string& name, const std::vector<uint8_t>& bytes) {
  Put(target, name, std::string(bytes.begin(), bytes.end()));
}
std::string ReadAll(const fs::path& p) { return *ReadFileText(p); }

// A crop of a real Kinect depth frame (PCL's test frames, in millimetres).
DepthImage DepthCrop(const fs::path& tiff, int x, int y, int w, int h) {
  cv::Mat m = cv::imread(tiff.string(), cv::IMREAD_UNCHANGED);
  if (m.type() != CV_16UC1) m.convertTo(m, CV_16UC1);
  DepthImage d(w, h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) d.at(u, v) = m.at<uint16_t>(y + v, x + u);
  return d;
}
ColorImage ColorCrop(const fs::path& tiff, int x, int y, int w, int h) {
  cv::Mat m = cv::imread(tiff.string(), cv::IMREAD_COLOR);
  ColorImage c(w, h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      for (int k = 0; k < 3; ++k) c.rgb[(size_t(v) * w + u) * 3 + k] = m.at<cv::Vec3b>(y + v, x + u)[2 - k];
  return c;
}

// The wire target's input: direction byte, then u16-length frames.
std::string WireInput(bool to_node, const net::Message& m, const std::vector<std::string>& blobs = {}) {
  v1::Envelope e = net::ToProto(m);
  e.set_version(v1::PROTOCOL_VERSION_1);
  std::string out(1, char(to_node ? 1 : 0));
  auto frame = [&](const std::string& f) {
    out += char(f.size() & 0xff);
    out += char(f.size() >> 8);
    out += f;
  };
  frame(e.SerializeAsString());
  for (const auto& b : blobs) frame(b);
  return out;
}

// The node_handlers target's input: u16-length frames, the envelope first.
std::string NodeInput(const net::Message& m) { return WireInput(true, m).substr(1); }

// The server_handlers target's input: its mode byte (server_handlers_fuzz.cc), then u16-length
// frames, the envelope first.
std::string ServerInput(int mode, const net::Message& m, const std::vector<std::string>& blobs = {}) {
  return char(mode) + WireInput(false, m, blobs).substr(1);
}

Intrinsics Kinect() { return {640, 480, 525, 525, 319.5, 239.5, {0.1, -0.2, 0, 0, 0.05}}; }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fuzz_corpus SOURCE_DIR OUT_DIR\n");
    return 2;
  }
  const fs::path src = argv[1];
  out_root = argv[2];
  const fs::path frames = src / "tests/data/kinect_frames";
  const fs::path depth_a = frames / "frame_20121214T142255.814212_depth.tiff";
  const fs::path depth_b = frames / "frame_20121214T142256.068683_depth.tiff";
  const fs::path rgb_a = frames / "frame_20121214T142255.814212_rgb.tiff";

  // Depth codec: real frame crops (ranked and direct), a frame of holes.
  const auto depth1 = EncodeDepthLossless(DepthCrop(depth_a, 280, 200, 48, 36));
  Put("depth_codec", "kinect_crop_48x36", depth1);
  Put("depth_codec", "kinect_crop_64x16", EncodeDepthLossless(DepthCrop(depth_b, 0, 100, 64, 16)));
  DepthImage holes(20, 10);
  Put("depth_codec", "holes_20x10", EncodeDepthLossless(holes));
  DepthImage ramp(40, 20);
  for (size_t i = 0; i < ramp.data.size(); ++i) ramp.data[i] = uint16_t(500 + 37 * i);
  Put("depth_codec", "many_values_40x20", EncodeDepthLossless(ramp));

  // JPEG: crops of the real Kinect colour frame, baseline and progressive, colour and grey.
  const ColorImage colour = ColorCrop(rgb_a, 300, 200, 40, 32);
  const Bytes jpeg = *EncodeColorJpeg(colour, 80);
  Put("jpeg", "kinect_rgb_40x32.jpg", jpeg);
  {
    cv::Mat m = cv::imread(rgb_a.string(), cv::IMREAD_COLOR)(cv::Rect(100, 100, 48, 24)).clone();
    std::vector<uint8_t> b;
    cv::imencode(".jpg", m, b, {cv::IMWRITE_JPEG_PROGRESSIVE, 1, cv::IMWRITE_JPEG_QUALITY, 70});
    Put("jpeg", "kinect_rgb_progressive_48x24.jpg", b);
    cv::Mat g;
    cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
    cv::imencode(".jpg", g, b, {cv::IMWRITE_JPEG_QUALITY, 60});
    Put("jpeg", "kinect_grey_48x24.jpg", b);
    // Motion-JPEG style: the same still without its DHT segments.
    std::vector<uint8_t> mjpeg;
    size_t i = 2;
    mjpeg.insert(mjpeg.end(), jpeg.begin(), jpeg.begin() + 2);
    while (i + 4 <= jpeg.size() && jpeg[i] == 0xFF && jpeg[i + 1] != 0xDA) {
      size_t len = size_t(jpeg[i + 2]) << 8 | jpeg[i + 3];
      if (jpeg[i + 1] != 0xC4) mjpeg.insert(mjpeg.end(), jpeg.begin() + i, jpeg.begin() + i + 2 + len);
      i += 2 + len;
    }
    mjpeg.insert(mjpeg.end(), jpeg.begin() + i, jpeg.end());
    Put("jpeg", "kinect_rgb_no_huffman_tables.jpg", mjpeg);
  }

  // Wire: a station's messages to the server (with blobs) and the server's to a node.
  net::Hello hello{.station_id = 2, .hostname = "station-2", .software_version = "hair-node 0.1.0"};
  hello.devices.push_back({net::DeviceKind::kDepth, "openni2", "sim://station/2", "A00362", "PS1080", Kinect()});
  hello.devices.push_back({net::DeviceKind::kDslr, "gphoto2", "usb:001,004", "0330", "Canon EOS 500D", Kinect()});
  Put("wire", "hello", WireInput(false, {1, 0, hello}));
  net::Heartbeat beat{.station_id = 2, .state = net::StationState::kStreaming, .fps = 29.97, .buffer_fill = 30, .buffer_capacity = 60};
  beat.usb_events.push_back({true, 0x045e, 0x02ae, "Xbox NUI Camera", 123456789});
  Put("wire", "heartbeat", WireInput(false, {2, 0, beat}));
  Put("wire", "clock_ping", WireInput(false, {3, 0, net::ClockPing{2, 7, 1234567890}}));
  net::CaptureResult result{.capture_id = "c-1", .station_id = 2, .ok = true, .max_skew_ns = 4'000'000, .depth_unit_m = 1e-3};
  result.frames.push_back({net::DeviceKind::kDepth, 1000, 5'000'000'000, 4'000'000});
  result.blobs.push_back({"depth", "application/x-hair-depth", net::DepthCodec::kHairLossless, 48, 36, depth1.size(), Sha256Hex(depth1)});
  result.blobs.push_back({"dslr", "image/jpeg", net::DepthCodec::kUnspecified, 40, 32, jpeg.size(), Sha256Hex(jpeg)});
  result.dslr_settings = {{"iso", "100"}, {"shutter", "1/125"}};
  Put("wire", "capture_result", WireInput(false, {4, 0, result}, {std::string(depth1.begin(), depth1.end()), std::string(jpeg.begin(), jpeg.end())}));
  Put("wire", "preview", WireInput(false, {5, 0, net::Preview{2, net::DeviceKind::kKinectRgb, 40, 32, 99}}, {std::string(jpeg.begin(), jpeg.end())}));
  Put("wire", "capture_request", WireInput(false, {6, 0, net::CaptureRequest{"wig-a", net::CaptureKind::kHair, 5, true}}));
  Put("wire", "reconstruct_request", WireInput(false, {7, 0, net::ReconstructRequest{"20261213T183745Z-wig-a", "rig.yaml", true}}));
  Put("wire", "calibrate_request", WireInput(false, {8, 0, net::CalibrateRequest{{"calib-0", "calib-1"}, "rig-a"}}));
  Put("wire", "welcome", WireInput(true, {9, 1, net::Welcome{2, "hair-server 0.1.0", 1000}}));
  Put("wire", "capture_command", WireInput(true, {10, 0, net::CaptureCommand{"c-1", net::CaptureKind::kCalibration, 5'000'000'000, 5, true, "calib"}}));
  Put("wire", "clock_pong", WireInput(true, {11, 3, net::ClockPong{7, 1234567890, 5'000'000'000, 5'000'000'100}}));
  Put("wire", "reject", WireInput(true, {12, 1, net::Reject{net::RejectReason::kDuplicateStation, "station 2 is live"}}));
  // The station's handlers: every message the server sends a node, and some it should not. The
  // target's server clock reads 1000 s, with ring frames about it (node_handlers_fuzz.cc).
  constexpr int64_t kServerNow = 1'000'000'000'000;
  Put("node_handlers", "welcome", NodeInput({9, 1, net::Welcome{2, "hair-server 0.1.0", 1000}}));
  Put("node_handlers", "reject_duplicate", NodeInput({12, 1, net::Reject{net::RejectReason::kDuplicateStation, "station 2 is live"}}));
  Put("node_handlers", "reject_version", NodeInput({12, 1, net::Reject{net::RejectReason::kVersionMismatch, "protocol 2"}}));
  Put("node_handlers", "clock_pong", NodeInput({11, 3, net::ClockPong{7, 1234567890, kServerNow, kServerNow + 100}}));
  Put("node_handlers", "capture_now", NodeInput({10, 0, net::CaptureCommand{"c-1", net::CaptureKind::kHair, kServerNow, 4, false, "wig"}}));
  Put("node_handlers", "capture_calibration", NodeInput({10, 0, net::CaptureCommand{"c-2", net::CaptureKind::kCalibration, kServerNow - 66'666'666, 2, true, "calib"}}));
  Put("node_handlers", "capture_far_ahead", NodeInput({10, 0, net::CaptureCommand{"c-3", net::CaptureKind::kHair, kServerNow + 3'600'000'000'000, 4, false, ""}}));
  Put("node_handlers", "heartbeat_unexpected", NodeInput({2, 0, net::Heartbeat{}}));
  Put("wire", "job_progress", WireInput(true, {13, 7, net::JobProgress{"job-1", net::JobState::kRunning, "fusion", 0.4, "icp", ""}}));

  // The server's handlers: every message a station or an operator sends (mode 0 from welcomed
  // station 1, 1 from a new station, 2 from an operator, 3 station 1's answer to a capture).
  {
    const std::string depth(depth1.begin(), depth1.end()), dslr(jpeg.begin(), jpeg.end());
    const Bytes rgb_png = *EncodeColorPng(colour);
    const std::string rgb(rgb_png.begin(), rgb_png.end());
    net::CaptureResult whole = result;
    whole.station_id = 1;
    whole.blobs.insert(whole.blobs.begin() + 1, {"kinect_rgb", "image/png", net::DepthCodec::kUnspecified, 40, 32, rgb.size(), Sha256Hex(rgb_png)});
    Put("server_handlers", "capture_answer_whole", ServerInput(3, {4, 0, whole}, {depth, rgb, dslr}));
    net::CaptureResult depth_only = whole;
    depth_only.blobs.resize(1);
    depth_only.dslr_settings.clear();
    Put("server_handlers", "capture_answer_depth", ServerInput(3, {4, 0, depth_only}, {depth}));
    net::CaptureResult mm = depth_only;
    mm.depth_unit_m = 1e-4;
    Put("server_handlers", "capture_answer_tenth_mm", ServerInput(3, {4, 0, mm}, {depth}));
    Put("server_handlers", "capture_answer_blob_missing", ServerInput(3, {4, 0, whole}, {depth}));
    // The photo, then a depth blob that does not decode: the station is left out, with no files.
    net::CaptureResult photo_first = whole;
    std::swap(photo_first.blobs[0], photo_first.blobs[2]);
    Put("server_handlers", "capture_answer_photo_then_bad_depth", ServerInput(3, {4, 0, photo_first}, {dslr, rgb, "not depth"}));
    net::CaptureResult failed{.capture_id = "c-1", .station_id = 1, .ok = false, .error = "the DSLR did not fire"};
    Put("server_handlers", "capture_answer_failed", ServerInput(3, {4, 0, failed}));
    Put("server_handlers", "capture_answer_heartbeat", ServerInput(3, {2, 0, beat}));
    net::Heartbeat beat1 = beat;
    beat1.station_id = 1;
    Put("server_handlers", "station_heartbeat", ServerInput(0, {2, 0, beat1}));
    Put("server_handlers", "station_clock_ping", ServerInput(0, {3, 0, net::ClockPing{1, 7, 1234567890}}));
    Put("server_handlers", "station_preview", ServerInput(0, {5, 0, net::Preview{1, net::DeviceKind::kKinectRgb, 40, 32, 99}}, {dslr}));
    Put("server_handlers", "station_result_unknown_capture", ServerInput(0, {4, 0, whole}, {depth, rgb, dslr}));
    Put("server_handlers", "station_hello_again", ServerInput(0, {1, 0, hello}));
    Put("server_handlers", "station_sends_a_command", ServerInput(0, {10, 0, net::CaptureCommand{"c-1", net::CaptureKind::kHair, 5, 1, false, "x"}}));
    Put("server_handlers", "new_station_hello", ServerInput(1, {1, 0, hello}));
    Put("server_handlers", "new_station_heartbeat", ServerInput(1, {2, 0, beat}));
    net::Hello same = hello;
    same.station_id = 1;
    Put("server_handlers", "new_station_duplicate_hello", ServerInput(1, {1, 0, same}));
    Put("server_handlers", "operator_list_stations", ServerInput(2, {6, 0, net::ListStationsRequest{}}));
    Put("server_handlers", "operator_capture", ServerInput(2, {6, 0, net::CaptureRequest{"wig-a", net::CaptureKind::kCalibration, 2, true}}));
    Put("server_handlers", "operator_capture_no_label", ServerInput(2, {6, 0, net::CaptureRequest{"", net::CaptureKind::kHair, 0, false}}));
    Put("server_handlers", "operator_list_sessions", ServerInput(2, {6, 0, net::ListSessionsRequest{}}));
    // The target's stores hold 20261213T183745Z-wig-a, 20261213T183700Z-calib-0 and rig.yaml.
    Put("server_handlers", "operator_calibrate", ServerInput(2, {8, 0, net::CalibrateRequest{{"20261213T183700Z-calib-0"}, "rig-a"}}));
    Put("server_handlers", "operator_calibrate_outside", ServerInput(2, {8, 0, net::CalibrateRequest{{"calib-0", "../calib-1"}, "rig-a"}}));
    Put("server_handlers", "operator_reconstruct", ServerInput(2, {7, 0, net::ReconstructRequest{"20261213T183745Z-wig-a", "rig", false}}));
    Put("server_handlers", "operator_job_status", ServerInput(2, {9, 0, net::JobStatusRequest{"calibrate-1"}}));
    Put("server_handlers", "operator_cancel_job", ServerInput(2, {9, 0, net::CancelJobRequest{"reconstruct-1"}}));
    Put("server_handlers", "operator_list_jobs", ServerInput(2, {9, 0, net::ListJobsRequest{}}));
    Put("server_handlers", "operator_watch", ServerInput(2, {9, 0, net::WatchRequest{}}));
    Put("server_handlers", "operator_sends_a_hello", ServerInput(2, {1, 0, hello}));
  }

  // Session manifest, listing the file the fuzz target's scratch session holds.
  SessionManifest m;
  m.capture_id = "c-1";
  m.label = "wig-a";
  m.created_utc = "2026-12-13T18:37:45Z";
  m.software_version = "hair-server 0.1.0";
  m.stations.push_back({1, true, "", 0.12, 4.0, {4.0, 37.3, 70.6}, 3});
  m.stations.push_back({2, false, "no result", 0, 0, {}, 0});
  const std::string depth_bytes = "depth bytes";
  m.files.push_back({"station-1/depth.png", depth_bytes.size(), Sha256Hex({reinterpret_cast<const uint8_t*>(depth_bytes.data()), depth_bytes.size()})});
  m.files.push_back({"station-1/dslr.jpg", 3, "00"});
  Put("session", "manifest.json", ManifestToJson(m));
  m.kind = "CAPTURE_KIND_CALIBRATION";
  m.partial = true;
  m.files.resize(1);
  Put("session", "calibration_manifest.json", ManifestToJson(m));

  // Rig YAML, written by the rig writer.
  RigCalibration rig;
  rig.source = "hair-calibrate 0.1.0";
  rig.created_utc = "2026-12-13T18:37:45Z";
  rig.sessions = {"calib-0", "calib-1"};
  rig.residuals["rgb_reprojection_rms_px"] = 0.31;
  rig.loop_closure_rotation_deg = 0.08;
  for (int id : {1, 2}) {
    StationCalibration s;
    s.station_id = id;
    s.depth = s.ir = s.rgb = Kinect();
    s.dslr = {4752, 3168, 4000, 4000, 2375.5, 1583.5, {}};
    s.ir_to_depth_offset_px = {5, 4};
    rig.stations.push_back(s);
  }
  const fs::path tmp = fs::temp_directory_path() / "hair-fuzz-corpus-rig.yaml";
  if (!WriteRigCalibration(tmp, rig).ok()) return 1;
  Put("rig_yaml", "rig.yaml", ReadAll(tmp));
  fs::remove(tmp);

  // Strand annotations.
  StrandAnnotations ann;
  ann.session = "wig-a";
  AnnotationView view{1, "station-1/dslr.jpg", 4752, 3168, std::array<int, 4>{1000, 500, 2000, 1500}, {}};
  view.strands.push_back({1, {{1200.5, 600.0}, {1250.0, 700.25}, {1300.0, 820.0}}});
  view.strands.push_back({2, {{1500, 650}, {1510, 900}}});
  ann.views.push_back(view);
  ann.views.push_back({3, "station-3/dslr.jpg", 4752, 3168, std::nullopt, {{7, {{10, 10}, {20, 30}}}}});
  Put("annotations", "annotations.json", StrandAnnotationsToJson(ann));

  // Strands: HAIR with and without per-strand segments, and .data.
  std::vector<Strand> strands(3);
  for (int s = 0; s < 3; ++s)
    for (int p = 0; p < 4 + s; ++p) strands[s].points.push_back({0.01f * s, 0.1f - 0.01f * p, 0.02f * p});
  HairFile hair = HairFile::FromStrands(strands, "fuzz seed");
  Put("strands", "three.hair", SerializeHair(hair));
  std::vector<Strand> even(2);
  for (auto& s : even) s.points = {{0, 0, 0}, {0, 1, 0}, {0, 2, 1}};
  HairFile fixed = HairFile::FromStrands(even, "default segments");
  fixed.arrays = 2;
  fixed.default_segments = 2;
  fixed.segments.clear();
  Put("strands", "default_segments.hair", SerializeHair(fixed));
  hair.arrays |= 4 | 8 | 16;
  hair.thickness.assign(hair.num_points(), 0.5f);
  hair.transparency.assign(hair.num_points(), 0.1f);
  hair.colors.assign(hair.num_points() * 3, 0.3f);
  Put("strands", "all_arrays.hair", SerializeHair(hair));
  Put("strands", "three.data", SerializeUscData(strands));

  // Clouds: PLY from the writers, an ascii PLY, and PCL's bunny scan (tests/data/bunny).
  PointCloud cloud;
  for (int i = 0; i < 12; ++i) {
    cloud.points.push_back({0.01f * i, 0.02f * (i % 3), 0.5f});
    cloud.colors.push_back({uint8_t(20 * i), 100, 200});
    cloud.normals.push_back({0, 0, 1});
  }
  const fs::path ply = fs::temp_directory_path() / "hair-fuzz-corpus.ply";
  if (!WritePly(ply, cloud).ok()) return 1;
  Put("clouds", "coloured_normals.ply", ReadAll(ply));
  TriangleMesh mesh{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{0, 1, 2}, {1, 3, 2}}};
  if (!WritePlyMesh(ply, mesh).ok()) return 1;
  Put("clouds", "mesh.ply", ReadAll(ply));
  fs::remove(ply);
  Put("clouds", "ascii.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n");
  Put("clouds", "bun4.pcd", ReadAll(src / "tests/data/bunny/bun4.pcd"));
  Put("clouds", "ascii_rgb_normals.pcd",
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4 4\n"
      "TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
      "0.1 0.2 0.3 4.2108e+06 0 0 1\n0.4 0.5 0.6 4.2108e+06 0 1 0\n");
  return 0;
}
