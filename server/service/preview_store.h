// The stations' latest live previews (small JPEGs a hair-node sends beside its heartbeats), kept
// by the serving thread for the web console's Stations page to show. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "common/net/messages.h"

namespace hair::service {

struct StationPreview {
  net::Preview info;  // station, kind (depth or RGB), size, server time it arrived
  std::string jpeg;   // the image, JPEG bytes
};

class PreviewStore {
 public:
  void Put(StationPreview preview);
  // The latest preview of a station's device kind, if one came.
  std::optional<StationPreview> Latest(int station_id, net::DeviceKind kind) const;

 private:
  mutable std::mutex mu_;
  std::map<std::pair<int, net::DeviceKind>, StationPreview> latest_;
};

}  // namespace hair::service
