#include "server/pipeline/calibration_inputs.h"

#include <algorithm>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"

namespace hair::pipeline {

namespace fs = std::filesystem;

namespace {

// The depth image around a board the IR camera saw: the corners' bounding box, wide enough for
// any IR-to-depth offset a Kinect has (under 10 px) and a square's margin.
Result<calib::DepthPatch> DepthAroundCorners(const fs::path& depth_png, double unit_m, const std::vector<Eigen::Vector2d>& corners) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(depth_png));
  auto depth = DecodeDepthPng(bytes, unit_m);
  if (!depth.ok()) return depth.status().WithContext(depth_png.string());
  double x_lo = 1e9, y_lo = 1e9, x_hi = -1e9, y_hi = -1e9;
  for (const auto& c : corners) x_lo = std::min(x_lo, c.x()), y_lo = std::min(y_lo, c.y()), x_hi = std::max(x_hi, c.x()), y_hi = std::max(y_hi, c.y());
  constexpr int kMargin = 40;
  calib::DepthPatch p;
  p.unit_m = depth->unit_m;
  p.x0 = std::clamp(int(x_lo) - kMargin, 0, depth->width - 1);
  p.y0 = std::clamp(int(y_lo) - kMargin, 0, depth->height - 1);
  p.width = std::clamp(int(x_hi) + kMargin, 0, depth->width - 1) - p.x0 + 1;
  p.height = std::clamp(int(y_hi) + kMargin, 0, depth->height - 1) - p.y0 + 1;
  p.data.resize(size_t(p.width) * size_t(p.height));
  for (int v = 0; v < p.height; ++v)
    for (int u = 0; u < p.width; ++u) p.data[size_t(v) * size_t(p.width) + size_t(u)] = depth->at(p.x0 + u, p.y0 + v);
  return p;
}

}  // namespace

calib::BoardView DetectBoardInFile(const std::string& path, const calib::BoardSpec& board) {
  calib::BoardView v;
  v.name = path;
  auto bytes = ReadFileBytes(path);
  if (!bytes.ok()) {
    v.problem = bytes.status().message();
    return v;
  }
  int w = 0, h = 0;
  auto gray = DecodeGray(*bytes, &w, &h);
  if (!gray.ok()) {
    v.problem = "not a readable image: " + gray.status().message();
    return v;
  }
  return calib::DetectBoard(path, gray->data(), w, h, board);
}

Result<std::vector<fs::path>> CalibrationSessions(const std::vector<std::string>& folders) {
  std::vector<fs::path> dirs;
  for (const auto& d : folders) {
    if (fs::exists(fs::path(d) / "manifest.json")) {
      dirs.emplace_back(d);
      continue;
    }
    auto inside = ListSessions(d);
    if (inside.empty()) return NotFound(d + " is neither a session (no manifest.json) nor a folder of sessions");
    size_t before = dirs.size();
    for (const auto& s : inside) {
      auto m = ReadManifest(s);
      if (m.ok() && m->IsCalibration()) dirs.push_back(s);
    }
    if (dirs.size() == before) return NotFound(d + " holds " + std::to_string(inside.size()) + " sessions and no calibration session among them");
  }
  return dirs;
}

Result<calib::RigObservations> LoadRigObservations(const std::vector<fs::path>& sessions, const calib::BoardSpec& board) {
  calib::RigObservations obs;
  for (const auto& dir : sessions) {
    HAIR_ASSIGN_OR_RETURN(SessionManifest m, ReadManifest(dir));
    if (!m.IsCalibration()) return InvalidArgument(dir.string() + " is a hair session, not a calibration session (hairctl capture --calibration)");
    const std::string name = dir.filename().string();
    for (const auto& st : m.stations) {
      if (!st.present) continue;
      const fs::path sd = dir / StationFolder(st.station_id);
      if (!obs.factory_dslr.count(st.station_id)) {
        if (auto text = ReadFileText(sd / "device.json"); text.ok())
          if (auto d = StationDevicesFromJson(*text, (sd / "device.json").string()); d.ok())
            if (const DeviceInfo* dslr = d->Find("dslr")) obs.factory_dslr[st.station_id] = dslr->factory_intrinsics;
      }
      for (const auto& [camera, file] : {std::pair{"ir", "ir.png"}, {"kinect_rgb", "kinect_rgb.png"}, {"dslr", "dslr.jpg"}}) {
        if (!fs::exists(sd / file)) continue;
        calib::BoardView v = DetectBoardInFile((sd / file).string(), board);
        v.name = name;
        if (v.found && std::string(camera) == "ir") {
          auto patch = DepthAroundCorners(sd / "depth.png", m.depth_unit_m, v.corners);
          if (!patch.ok()) return patch.status().WithContext(name + " station " + std::to_string(st.station_id));
          obs.depth[st.station_id][name] = std::move(patch).value();
        }
        obs.views[st.station_id][camera].push_back(std::move(v));
      }
    }
    obs.sessions.push_back(fs::absolute(dir).string());
  }
  return obs;
}

}  // namespace hair::pipeline
