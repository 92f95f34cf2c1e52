// The session store (DESIGN §5): atomic session folders, manifest with sha256 of every file, verify.
#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair {

namespace fs = std::filesystem;

struct ManifestFile {
  std::string path;  // relative to the session folder
  uint64_t size_bytes = 0;
  std::string sha256;
};

struct ManifestStation {
  int station_id = 0;
  bool present = false;
  std::string missing_reason;
  double clock_offset_ms = 0;
  double max_skew_ms = 0;
  std::vector<double> frame_skews_ms;
  int depth_frames = 0;
  // Each averaged frame's device timestamp and its time on the server clock.
  std::vector<uint64_t> frame_device_timestamps_us;
  std::vector<int64_t> frame_server_times_ns;
};

// Field for field the hair.v1.SessionManifest message; written as its proto3 JSON form.
struct SessionManifest {
  int format_version = 1;
  std::string capture_id;
  std::string kind = "CAPTURE_KIND_HAIR";  // or "CAPTURE_KIND_CALIBRATION"
  std::string label;
  std::string created_utc;
  std::string software_version;
  bool partial = false;
  double depth_unit_m = 1e-3;
  std::vector<ManifestStation> stations;
  std::vector<ManifestFile> files;
  std::string source = "rig";  // "rig" or "simulator"

  bool IsCalibration() const { return kind == "CAPTURE_KIND_CALIBRATION"; }
  const ManifestStation* Station(int id) const;
};

std::string ManifestToJson(const SessionManifest& m);
Result<SessionManifest> ManifestFromJson(const std::string& json, const std::string& where);

// "20261213T183745Z-label": a session folder name. The label may hold [A-Za-z0-9._-] only.
Result<std::string> SessionFolderName(int64_t wall_ns, const std::string& label);

// Writes one session into "<root>/.<name>.tmp", then fsyncs and renames it to "<root>/<name>".
// A writer destroyed before Commit removes its temporary folder, so no half session is left.
class SessionWriter {
 public:
  static Result<SessionWriter> Begin(const fs::path& root, const std::string& name);
  SessionWriter(SessionWriter&&) noexcept;
  SessionWriter& operator=(SessionWriter&&) = delete;
  ~SessionWriter();

  Status AddFile(const std::string& relative_path, std::span<const uint8_t> bytes);
  Status AddFile(const std::string& relative_path, const std::string& text);
  // Fills manifest.files, writes manifest.json, syncs and renames. Returns the final folder.
  Result<fs::path> Commit(SessionManifest manifest);

 private:
  SessionWriter(fs::path root, std::string name);
  fs::path root_, tmp_;
  std::string name_;
  std::vector<ManifestFile> files_;
  bool committed_ = false;
};

// Reads <session>/manifest.json.
Result<SessionManifest> ReadManifest(const fs::path& session_dir);

struct SessionProblem {
  std::string path;  // relative path, or "manifest.json"
  std::string what;  // "missing", "size 10 != 12", "sha256 mismatch", "not listed in the manifest"
};
struct VerifyReport {
  int files_checked = 0;
  std::vector<SessionProblem> problems;
  bool ok() const { return problems.empty(); }
  std::string BriefReport() const;
};
// Checks every file the manifest lists, by size and sha256, and flags files it does not list.
Result<VerifyReport> VerifySession(const fs::path& session_dir);

// Session folders under root (skipping temporaries), sorted by name.
std::vector<fs::path> ListSessions(const fs::path& root);

// Removes the "<root>/.<name>.tmp" folders a writer left when its process died before Commit
// (a server killed while writing). Such a write can never be finished: its frames are gone.
// Returns the names of the sessions whose writes were removed; a folder that cannot be removed
// is an error naming it.
Result<std::vector<std::string>> RemoveUnfinishedSessionWrites(const fs::path& root);

}  // namespace hair
