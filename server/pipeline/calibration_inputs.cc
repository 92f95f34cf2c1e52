#include "server/pipeline/calibration_inputs.h"

#include <algorithm>
#include <atomic>
#include <optional>
#include <thread>

#include "common/codec/image_codec.h"
#include "common/codec/jpeg_region.h"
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
  for (const auto& c : corners)
    x_lo = std::min(x_lo, c.x()), y_lo = std::min(y_lo, c.y()), x_hi = std::max(x_hi, c.x()), y_hi = std::max(y_hi, c.y());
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

calib::BoardView DetectBoardInFile(const std::string& path, const calib::BoardSpec& board, calib::DetectorOrder order) {
  calib::BoardView v;
  v.name = path;
  auto bytes = ReadFileBytes(path);
  if (!bytes.ok()) {
    v.problem = bytes.status().message();
    return v;
  }
  int w = 0, h = 0;
  // A large JPEG (a DSLR still) is searched as it decodes at a quarter of its size; only the
  // rectangle around a board found there is decoded at full size.
  const bool jpeg = bytes->size() > 3 && (*bytes)[0] == 0xFF && (*bytes)[1] == 0xD8;
  if (jpeg) {
    calib::GrayImage reduced;
    auto small = DecodeGrayReduced(*bytes, 4, &reduced.width, &reduced.height);
    if (!small.ok()) {
      v.problem = "not a readable image: " + small.status().message();
      return v;
    }
    if (reduced.width * 4 > 2560) {
      reduced.pixels = std::move(small).value();
      return calib::DetectBoardReduced(
          path, reduced, 4,
          [&](int x0, int y0, int width, int height) -> Result<calib::GrayImage> {
            HAIR_ASSIGN_OR_RETURN(JpegRegion r, DecodeJpegGrayRegion(*bytes, x0, y0, width, height));
            calib::GrayImage g;
            g.width = r.width, g.height = r.height, g.x0 = r.x0, g.y0 = r.y0, g.full_width = r.full_width, g.full_height = r.full_height;
            g.pixels = std::move(r.pixels);
            return g;
          },
          board, order);
    }
  }
  auto gray = DecodeGray(*bytes, &w, &h);
  if (!gray.ok()) {
    v.problem = "not a readable image: " + gray.status().message();
    return v;
  }
  return calib::DetectBoard(path, gray->data(), w, h, board, order);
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

Result<calib::RigObservations> LoadRigObservations(const std::vector<fs::path>& sessions, const calib::BoardSpec& board, int threads,
                                                   const std::function<bool(size_t done, size_t total)>& progress) {
  calib::RigObservations obs;
  // One task per image; the IR image's task also cuts the depth around the board it finds.
  struct Task {
    int station_id = 0;
    std::string camera, session, image;
    fs::path depth_png;
    double depth_unit_m = 0;
    calib::BoardView view;
    std::optional<calib::DepthPatch> depth;
    Status status = Status::Ok();
  };
  std::vector<Task> tasks;
  for (const auto& dir : sessions) {
    HAIR_ASSIGN_OR_RETURN(SessionManifest m, ReadManifest(dir));
    if (!m.IsCalibration()) return InvalidArgument(dir.string() + " is a hair session, not a calibration session (hairctl capture --calibration)");
    const std::string name = dir.filename().string();
    for (const auto& st : m.stations) {
      if (!st.present) continue;
      const fs::path sd = dir / StationFolder(st.station_id);
      if (!fs::is_directory(sd))
        return NotFound(sd.string() + " is missing, but the manifest lists station " + std::to_string(st.station_id) + " as present");
      if (!obs.factory_dslr.count(st.station_id)) {
        if (auto text = ReadFileText(sd / "device.json"); text.ok())
          if (auto d = StationDevicesFromJson(*text, (sd / "device.json").string()); d.ok())
            if (const DeviceInfo* dslr = d->Find("dslr")) obs.factory_dslr[st.station_id] = dslr->factory_intrinsics;
      }
      if (!obs.factory_depth.count(st.station_id)) {
        if (auto text = ReadFileText(sd / "device.json"); text.ok())
          if (auto d = StationDevicesFromJson(*text, (sd / "device.json").string()); d.ok()) {
            if (const DeviceInfo* rgb = d->Find("kinect_rgb")) obs.factory_rgb[st.station_id] = rgb->factory_intrinsics;
            if (const DeviceInfo* depth = d->Find("depth")) obs.factory_depth[st.station_id] = depth->factory_intrinsics;
          }
      }
      for (const auto& [camera, file] : {std::pair{"ir", "ir.png"}, {"kinect_rgb", "kinect_rgb.png"}, {"dslr", "dslr.jpg"}}) {
        if (!fs::exists(sd / file)) continue;
        Task t;
        t.station_id = st.station_id, t.camera = camera, t.session = name, t.image = (sd / file).string();
        if (t.camera == "ir") t.depth_png = sd / "depth.png", t.depth_unit_m = m.depth_unit_m;
        tasks.push_back(std::move(t));
      }
    }
    obs.sessions.push_back(fs::absolute(dir).string());
  }
  std::atomic<size_t> next{0}, done{0};
  std::atomic<bool> cancelled{false};
  auto work = [&] {
    for (size_t i = next++; i < tasks.size() && !cancelled; i = next++) {
      Task& t = tasks[i];
      t.view = DetectBoardInFile(t.image, board, t.camera == "kinect_rgb" ? calib::DetectorOrder::kSectorFirst : calib::DetectorOrder::kClassicFirst);
      t.view.name = t.session;
      if (t.view.found && !t.depth_png.empty()) {
        auto patch = DepthAroundCorners(t.depth_png, t.depth_unit_m, t.view.corners);
        if (patch.ok())
          t.depth = std::move(patch).value();
        else
          t.status = patch.status().WithContext(t.session + " station " + std::to_string(t.station_id));
      }
      if (progress && !progress(++done, tasks.size())) cancelled = true;
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < std::max(1, threads); ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (cancelled) return Cancelled("cancelled while finding the boards");
  for (auto& t : tasks) {
    if (!t.status.ok()) return t.status;
    if (t.depth) obs.depth[t.station_id][t.session] = std::move(*t.depth);
    obs.views[t.station_id][t.camera].push_back(std::move(t.view));
  }
  return obs;
}

}  // namespace hair::pipeline
