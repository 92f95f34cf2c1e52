#include "server/service/capture_session.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <span>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/geometry/depth.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"

namespace hair::service {
namespace {

std::span<const uint8_t> AsBytes(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

// The station's depth in the session's unit, as a 16-bit PNG.
Result<Bytes> SessionDepthPng(int id, const net::BlobInfo& blob, const std::string& bytes, double unit_m) {
  const std::string who = "station " + std::to_string(id);
  if (blob.depth_codec != net::DepthCodec::kHairLossless) return InvalidArgument(who + " sent depth in an unknown codec");
  if (!(unit_m >= 1e-5 && unit_m <= 1e-2))
    return InvalidArgument(who + " sent depth in units of " + std::to_string(unit_m) + " m; expected 1e-5..1e-2 m");
  auto depth = DecodeDepthLossless(AsBytes(bytes), unit_m);
  if (!depth.ok()) return depth.status().WithContext(who + " depth");
  // One unit per session: a station that counts in other units is converted.
  if (std::abs(unit_m - kSessionDepthUnitM) > 1e-12) {
    for (uint16_t& d : depth->data) d = uint16_t(std::min(65535.0, std::round(d * unit_m / kSessionDepthUnitM)));
    depth->unit_m = kSessionDepthUnitM;
  }
  return EncodeDepthPng(*depth);
}

StationDevices DevicesOf(int id, const RegisteredStation* station) {
  StationDevices dev;
  dev.station_id = id;
  if (!station) return dev;
  dev.hostname = station->hello.hostname;
  for (const auto& d : station->hello.devices)
    dev.devices.push_back({net::DeviceKindName(d.kind), d.driver, d.serial, d.model, d.factory_intrinsics});
  return dev;
}

// station-<n>/: depth.png, depth_count.png, kinect_rgb.png, ir.png, dslr.jpg and device.json.
// Every file is made before any is added, so a station whose result cannot be stored leaves no
// files in the session, only its reason in the manifest.
Status WriteStation(SessionWriter& w, int id, const StationResult& r, const RegisteredStation* station, std::vector<std::string>& warnings) {
  const std::string sd = StationFolder(id);
  std::vector<std::pair<std::string, std::span<const uint8_t>>> files;
  std::vector<Bytes> made;  // the files converted here (the depth PNG); the others are the blobs' bytes
  made.reserve(r.result.blobs.size());
  for (size_t i = 0; i < r.result.blobs.size(); ++i) {
    const net::BlobInfo& b = r.result.blobs[i];
    const std::string& bytes = r.blobs[i];
    if (b.name == "depth") {
      HAIR_ASSIGN_OR_RETURN(Bytes png, SessionDepthPng(id, b, bytes, r.result.depth_unit_m));
      made.push_back(std::move(png));
      files.emplace_back(sd + "/depth.png", made.back());
    } else if (b.name == "depth_count" || b.name == "kinect_rgb" || b.name == "ir") {
      files.emplace_back(sd + "/" + b.name + ".png", AsBytes(bytes));
    } else if (b.name == "dslr") {
      files.emplace_back(sd + "/dslr.jpg", AsBytes(bytes));
    } else {
      warnings.push_back("station " + std::to_string(id) + " sent an unknown blob '" + b.name + "'; not stored");
    }
  }
  for (const auto& [path, bytes] : files) HAIR_RETURN_IF_ERROR(w.AddFile(path, bytes));
  return w.AddFile(sd + "/device.json", StationDevicesToJson(DevicesOf(id, station)));
}

// A station's files written into the session, and its line in the manifest and in the reply:
// present with its skews, or missing with the reason.
std::pair<ManifestStation, net::StationSkew> StationEntry(SessionWriter& writer, const PendingCapture& c, int id, const RegisteredStation* station,
                                                          std::vector<std::string>& warnings) {
  ManifestStation ms;
  ms.station_id = id;
  net::StationSkew sk;
  sk.station_id = id;
  auto missing = [&](const std::string& why) {
    ms.missing_reason = sk.error = why;
    return std::pair(ms, sk);
  };
  auto rit = c.results.find(id);
  if (rit == c.results.end()) {
    auto why = c.missing.find(id);
    return missing(why != c.missing.end() ? why->second : "no result");
  }
  if (Status st = WriteStation(writer, id, rit->second, station, warnings); !st.ok()) return missing(st.message());
  const net::CaptureResult& r = rit->second.result;
  ms.present = sk.present = true;
  ms.depth_frames = int(r.frames.size());
  ms.max_skew_ms = sk.max_skew_ms = r.max_skew_ns * 1e-6;
  for (const auto& f : r.frames) {
    ms.frame_skews_ms.push_back(f.skew_ns * 1e-6);
    ms.frame_device_timestamps_us.push_back(f.device_timestamp_us);
    ms.frame_server_times_ns.push_back(f.server_time_ns);
  }
  if (station) ms.clock_offset_ms = station->last.clock_offset_ms;
  return {ms, sk};
}

}  // namespace

Result<WrittenSession> WriteCaptureSession(const std::filesystem::path& session_root, const PendingCapture& c, const StationRegistry& registry) {
  WrittenSession out;
  net::CaptureReply& reply = out.reply;
  reply.capture_id = c.id;
  HAIR_ASSIGN_OR_RETURN(std::string name, SessionFolderName(c.wall_ns, c.request.label));
  HAIR_ASSIGN_OR_RETURN(SessionWriter writer, SessionWriter::Begin(session_root, name));
  SessionManifest m;
  m.capture_id = c.id;
  m.kind = c.request.kind == net::CaptureKind::kCalibration ? "CAPTURE_KIND_CALIBRATION" : "CAPTURE_KIND_HAIR";
  m.label = c.request.label;
  m.created_utc = UtcIso8601(c.wall_ns);
  m.software_version = std::string("hair-server ") + HAIR_VERSION;
  m.source = "rig";
  m.depth_unit_m = kSessionDepthUnitM;
  std::set<int> all;
  for (const auto& [id, command] : c.commands) all.insert(id);
  for (const auto& [id, why] : c.missing) all.insert(id);
  for (int id : all) {
    auto [ms, sk] = StationEntry(writer, c, id, registry.Find(id), out.warnings);
    m.stations.push_back(std::move(ms));
    reply.skews.push_back(std::move(sk));
  }
  m.partial = false;
  for (const auto& s : m.stations) m.partial |= !s.present;
  HAIR_ASSIGN_OR_RETURN(out.dir, writer.Commit(m));
  reply.session_path = std::filesystem::absolute(out.dir).string();
  for (const auto& [id, r] : c.results) reply.wire_bytes += r.wire_bytes;
  reply.partial = m.partial;
  return out;
}

}  // namespace hair::service
