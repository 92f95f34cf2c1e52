// The session writer of hair-server (DESIGN §5): a due capture, with the results its stations
// sent, becomes one session folder in the store through common/io's SessionWriter (temporary
// name, fsync, rename), and the reply the operator gets: path, partial or not, skew per station.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/messages.h"
#include "server/service/capture_coordinator.h"
#include "server/service/station_registry.h"

namespace hair::service {

struct WrittenSession {
  std::filesystem::path dir;
  // The operator's answer; trigger_to_disk_s is left for the caller, who holds the clock.
  net::CaptureReply reply;
  // Things worth a log line that did not stop the session (a blob of an unknown name).
  std::vector<std::string> warnings;
};

// Writes the session of a capture into session_root. A station whose blobs cannot be stored
// (unknown depth codec, a depth unit outside 1e-5..1e-2 m, a depth stream that does not decode)
// is missing from the session with that reason, which makes it partial. Devices and clock
// offsets come from the registry as it stands. An error only when the session cannot be written.
Result<WrittenSession> WriteCaptureSession(const std::filesystem::path& session_root, const PendingCapture& capture, const StationRegistry& registry);

}  // namespace hair::service
