#include "common/io/session_reader.h"

#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/json_types.h"

namespace hair {

using nlohmann::json;

const DeviceInfo* StationDevices::Find(const std::string& kind) const {
  for (const auto& d : devices)
    if (d.kind == kind) return &d;
  return nullptr;
}

std::string StationDevicesToJson(const StationDevices& d) {
  json j{{"station_id", d.station_id}, {"hostname", d.hostname}, {"devices", json::array()}};
  for (const auto& dev : d.devices) {
    j["devices"].push_back({{"kind", dev.kind},
                            {"driver", dev.driver},
                            {"serial", dev.serial},
                            {"model", dev.model},
                            {"factory_intrinsics", IntrinsicsToJson(dev.factory_intrinsics)}});
  }
  return j.dump(2) + "\n";
}

Result<StationDevices> StationDevicesFromJson(const std::string& text, const std::string& where) {
  StationDevices d;
  try {
    json j = json::parse(text);
    d.station_id = j.at("station_id").get<int>();
    d.hostname = j.value("hostname", "");
    for (const auto& jd : j.at("devices")) {
      DeviceInfo dev;
      dev.kind = jd.at("kind").get<std::string>();
      dev.driver = jd.value("driver", "");
      dev.serial = jd.value("serial", "");
      dev.model = jd.value("model", "");
      HAIR_ASSIGN_OR_RETURN(dev.factory_intrinsics, IntrinsicsFromJson(jd.at("factory_intrinsics"), where + " device " + dev.kind));
      d.devices.push_back(dev);
    }
  } catch (const json::exception& e) {
    return DataLoss(where + ": malformed device.json: " + e.what());
  }
  return d;
}

std::string StationFolder(int station_id) { return "station-" + std::to_string(station_id); }

Result<StationFrames> LoadStationFrames(const std::filesystem::path& dir, const SessionManifest& m, int id) {
  const ManifestStation* ms = m.Station(id);
  if (!ms) return NotFound(dir.string() + ": the manifest lists no station " + std::to_string(id));
  if (!ms->present) return NotFound(dir.string() + ": station " + std::to_string(id) + " is missing from this capture (" + ms->missing_reason + ")");
  StationFrames f;
  f.station_id = id;
  fs::path sd = dir / StationFolder(id);
  auto context = [&](const char* file) { return (sd / file).string(); };

  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> depth_png, ReadFileBytes(sd / "depth.png"));
  auto depth = DecodeDepthPng(depth_png, m.depth_unit_m);
  if (!depth.ok()) return depth.status().WithContext(context("depth.png"));
  f.depth = std::move(depth).value();

  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> count_png, ReadFileBytes(sd / "depth_count.png"));
  int w = 0, h = 0;
  auto count = DecodeGrayPng(count_png, &w, &h);
  if (!count.ok()) return count.status().WithContext(context("depth_count.png"));
  if (w != f.depth.width || h != f.depth.height)
    return DataLoss(context("depth_count.png") + ": " + std::to_string(w) + "x" + std::to_string(h) + ", depth.png is " +
                    std::to_string(f.depth.width) + "x" + std::to_string(f.depth.height));
  f.depth_count = std::move(count).value();

  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> rgb_png, ReadFileBytes(sd / "kinect_rgb.png"));
  auto rgb = DecodeColor(rgb_png);
  if (!rgb.ok()) return rgb.status().WithContext(context("kinect_rgb.png"));
  f.kinect_rgb = std::move(rgb).value();

  if (fs::exists(sd / "dslr.jpg")) {
    HAIR_ASSIGN_OR_RETURN(f.dslr_jpeg, ReadFileBytes(sd / "dslr.jpg"));
  }
  if (fs::exists(sd / "ir.png")) {
    HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> ir_png, ReadFileBytes(sd / "ir.png"));
    auto ir = DecodeGrayPng(ir_png, &f.ir_width, &f.ir_height);
    if (!ir.ok()) return ir.status().WithContext(context("ir.png"));
    f.ir = std::move(ir).value();
  }
  HAIR_ASSIGN_OR_RETURN(std::string dev_text, ReadFileText(sd / "device.json"));
  HAIR_ASSIGN_OR_RETURN(f.devices, StationDevicesFromJson(dev_text, context("device.json")));
  return f;
}

}  // namespace hair
