#include "server/service/preview_store.h"

namespace hair::service {

void PreviewStore::Put(StationPreview preview) {
  std::lock_guard lock(mu_);
  latest_[{preview.info.station_id, preview.info.kind}] = std::move(preview);
}

std::optional<StationPreview> PreviewStore::Latest(int station_id, net::DeviceKind kind) const {
  std::lock_guard lock(mu_);
  auto it = latest_.find({station_id, kind});
  if (it == latest_.end()) return std::nullopt;
  return it->second;
}

}  // namespace hair::service
