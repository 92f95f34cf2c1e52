#include "server/pipeline/calibration_inputs.h"

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"

namespace hair::pipeline {

namespace fs = std::filesystem;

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
        obs.views[st.station_id][camera].push_back(std::move(v));
      }
    }
    obs.sessions.push_back(fs::absolute(dir).string());
  }
  return obs;
}

}  // namespace hair::pipeline
