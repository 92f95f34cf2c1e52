#include "common/io/session_store.h"

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "common/core/clock.h"
#include "common/io/file_util.h"

namespace hair {

using nlohmann::json;

const ManifestStation* SessionManifest::Station(int id) const {
  for (const auto& s : stations)
    if (s.station_id == id) return &s;
  return nullptr;
}

std::string ManifestToJson(const SessionManifest& m) {
  json j;
  j["format_version"] = m.format_version;
  j["capture_id"] = m.capture_id;
  j["kind"] = m.kind;
  j["label"] = m.label;
  j["created_utc"] = m.created_utc;
  j["software_version"] = m.software_version;
  j["partial"] = m.partial;
  j["depth_unit_m"] = m.depth_unit_m;
  j["source"] = m.source;
  j["stations"] = json::array();
  for (const auto& s : m.stations) {
    json js{{"station_id", s.station_id},           {"present", s.present},
            {"clock_offset_ms", s.clock_offset_ms}, {"max_skew_ms", s.max_skew_ms},
            {"frame_skews_ms", s.frame_skews_ms},   {"depth_frames", s.depth_frames}};
    if (!s.missing_reason.empty()) js["missing_reason"] = s.missing_reason;
    if (!s.frame_device_timestamps_us.empty()) js["frame_device_timestamps_us"] = s.frame_device_timestamps_us;
    if (!s.frame_server_times_ns.empty()) js["frame_server_times_ns"] = s.frame_server_times_ns;
    j["stations"].push_back(js);
  }
  j["files"] = json::array();
  for (const auto& f : m.files) j["files"].push_back({{"path", f.path}, {"size_bytes", f.size_bytes}, {"sha256", f.sha256}});
  return j.dump(2) + "\n";
}

// An integer value. nlohmann converts a float to an integer with a plain cast, undefined past the
// type's range, so the kind and the range are checked first.
template <typename T>
Result<T> IntegerOf(const json& v, const std::string& what) {
  bool fits = false;
  if (v.is_number_unsigned()) {
    fits = v.get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max());
  } else if (v.is_number_integer()) {
    const int64_t x = v.get<int64_t>();
    fits = x >= int64_t(std::numeric_limits<T>::min()) && (x < 0 || uint64_t(x) <= uint64_t(std::numeric_limits<T>::max()));
  }
  if (!fits)
    return DataLoss(what + " is " + v.dump() + ", expected an integer from " + std::to_string(std::numeric_limits<T>::min()) + " to " +
                    std::to_string(std::numeric_limits<T>::max()));
  return v.get<T>();
}

// An integer field (or `fallback` when it is absent).
template <typename T>
Result<T> IntegerField(const json& obj, const char* key, const std::string& where, std::optional<T> fallback = std::nullopt) {
  if (!obj.is_object()) return DataLoss(where + ": " + obj.type_name() + " where an object with '" + key + "' was expected");
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (fallback) return *fallback;
    return DataLoss(where + ": '" + key + "' is missing");
  }
  return IntegerOf<T>(*it, where + ": '" + key + "'");
}

// An optional array of integers (absent: empty).
template <typename T>
Result<std::vector<T>> IntegerArrayField(const json& obj, const char* key, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) return std::vector<T>{};
  if (!it->is_array()) return DataLoss(where + ": '" + key + "' is " + it->type_name() + ", expected an array of integers");
  std::vector<T> out;
  out.reserve(it->size());
  for (size_t i = 0; i < it->size(); ++i) {
    HAIR_ASSIGN_OR_RETURN(T v, IntegerOf<T>((*it)[i], where + ": '" + key + "'[" + std::to_string(i) + "]"));
    out.push_back(v);
  }
  return out;
}

Result<SessionManifest> ManifestFromJson(const std::string& text, const std::string& where) {
  SessionManifest m;
  try {
    json j = json::parse(text);
    HAIR_ASSIGN_OR_RETURN(m.format_version, IntegerField<int>(j, "format_version", where));
    if (m.format_version != 1)
      return InvalidArgument(where + ": manifest format_version " + std::to_string(m.format_version) + ", this build reads 1");
    m.capture_id = j.at("capture_id").get<std::string>();
    m.kind = j.at("kind").get<std::string>();
    if (m.kind != "CAPTURE_KIND_HAIR" && m.kind != "CAPTURE_KIND_CALIBRATION")
      return InvalidArgument(where + ": manifest kind '" + m.kind + "', expected CAPTURE_KIND_HAIR or CAPTURE_KIND_CALIBRATION");
    m.label = j.value("label", "");
    m.created_utc = j.value("created_utc", "");
    m.software_version = j.value("software_version", "");
    m.partial = j.value("partial", false);
    m.depth_unit_m = j.value("depth_unit_m", 1e-3);
    m.source = j.value("source", "rig");
    for (const auto& js : j.at("stations")) {
      ManifestStation s;
      HAIR_ASSIGN_OR_RETURN(s.station_id, IntegerField<int>(js, "station_id", where + ": stations"));
      s.present = js.value("present", false);
      s.missing_reason = js.value("missing_reason", "");
      s.clock_offset_ms = js.value("clock_offset_ms", 0.0);
      s.max_skew_ms = js.value("max_skew_ms", 0.0);
      s.frame_skews_ms = js.value("frame_skews_ms", std::vector<double>{});
      HAIR_ASSIGN_OR_RETURN(s.depth_frames, IntegerField<int>(js, "depth_frames", where + ": stations", 0));
      HAIR_ASSIGN_OR_RETURN(s.frame_device_timestamps_us, IntegerArrayField<uint64_t>(js, "frame_device_timestamps_us", where + ": stations"));
      HAIR_ASSIGN_OR_RETURN(s.frame_server_times_ns, IntegerArrayField<int64_t>(js, "frame_server_times_ns", where + ": stations"));
      m.stations.push_back(s);
    }
    for (const auto& jf : j.at("files")) {
      ManifestFile f{jf.at("path").get<std::string>(), 0, jf.at("sha256").get<std::string>()};
      HAIR_ASSIGN_OR_RETURN(f.size_bytes, IntegerField<uint64_t>(jf, "size_bytes", where + ": files"));
      const fs::path p(f.path);
      if (f.path.empty() || !p.is_relative() || p.lexically_normal().string().rfind("..", 0) == 0)
        return DataLoss(where + ": file '" + f.path + "' is not a relative path inside the session");
      m.files.push_back(std::move(f));
    }
  } catch (const json::exception& e) {
    return DataLoss(where + ": malformed manifest: " + e.what());
  }
  return m;
}

Result<std::string> SessionFolderName(int64_t wall_ns, const std::string& label) {
  if (label.empty()) return InvalidArgument("session label is empty; give a short name such as 'wig-a'");
  for (char c : label) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
      return InvalidArgument("session label '" + label + "' has the character '" + std::string(1, c) +
                             "'; use letters, digits, '.', '_' and '-' only");
  }
  return UtcCompact(wall_ns) + "-" + label;
}

SessionWriter::SessionWriter(fs::path root, std::string name) : root_(std::move(root)), tmp_(root_ / ("." + name + ".tmp")), name_(std::move(name)) {}

SessionWriter::SessionWriter(SessionWriter&& o) noexcept
    : root_(std::move(o.root_)), tmp_(std::move(o.tmp_)), name_(std::move(o.name_)), files_(std::move(o.files_)), committed_(o.committed_) {
  o.committed_ = true;  // the moved-from writer owns nothing
}

SessionWriter::~SessionWriter() {
  if (!committed_ && !tmp_.empty()) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

Result<SessionWriter> SessionWriter::Begin(const fs::path& root, const std::string& name) {
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) return IoError("cannot create session root " + root.string() + ": " + ec.message());
  if (fs::exists(root / name)) return FailedPrecondition("session " + (root / name).string() + " already exists; it is never overwritten");
  SessionWriter w(root, name);
  fs::remove_all(w.tmp_, ec);
  fs::create_directories(w.tmp_, ec);
  if (ec) return IoError("cannot create " + w.tmp_.string() + ": " + ec.message());
  return w;
}

Status SessionWriter::AddFile(const std::string& rel, std::span<const uint8_t> bytes) {
  if (committed_) return FailedPrecondition("session " + name_ + " is already committed");
  fs::path rp(rel);
  if (rp.is_absolute() || rel.find("..") != std::string::npos || rel == "manifest.json")
    return InvalidArgument("session file path '" + rel + "' must be relative, inside the session, and not manifest.json");
  fs::path full = tmp_ / rp;
  std::error_code ec;
  fs::create_directories(full.parent_path(), ec);
  if (ec) return IoError("cannot create " + full.parent_path().string() + ": " + ec.message());
  HAIR_RETURN_IF_ERROR(WriteFileSynced(full, bytes));
  files_.push_back({rel, bytes.size(), Sha256Hex(bytes)});
  return Status::Ok();
}

Status SessionWriter::AddFile(const std::string& rel, const std::string& text) {
  return AddFile(rel, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

Result<fs::path> SessionWriter::Commit(SessionManifest manifest) {
  if (committed_) return FailedPrecondition("session " + name_ + " is already committed");
  manifest.files = files_;
  HAIR_RETURN_IF_ERROR(WriteFileSynced(tmp_ / "manifest.json", ManifestToJson(manifest)));
  for (const auto& entry : fs::recursive_directory_iterator(tmp_)) {
    if (entry.is_directory()) HAIR_RETURN_IF_ERROR(SyncDirectory(entry.path()));
  }
  HAIR_RETURN_IF_ERROR(SyncDirectory(tmp_));
  fs::path final_dir = root_ / name_;
  std::error_code ec;
  fs::rename(tmp_, final_dir, ec);
  if (ec) return IoError("cannot rename " + tmp_.string() + " to " + final_dir.string() + ": " + ec.message());
  HAIR_RETURN_IF_ERROR(SyncDirectory(root_));
  committed_ = true;
  return final_dir;
}

Result<SessionManifest> ReadManifest(const fs::path& dir) {
  fs::path p = dir / "manifest.json";
  if (!fs::exists(p)) return NotFound(p.string() + " is missing: " + dir.string() + " is not a session folder");
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(p));
  return ManifestFromJson(text, p.string());
}

std::string VerifyReport::BriefReport() const {
  if (ok()) return "session OK: " + std::to_string(files_checked) + " files match the manifest";
  std::string s = std::to_string(problems.size()) + " problem(s) in " + std::to_string(files_checked) + " files:";
  for (const auto& p : problems) s += "\n  " + p.path + ": " + p.what;
  return s;
}

Result<VerifyReport> VerifySession(const fs::path& dir) {
  HAIR_ASSIGN_OR_RETURN(SessionManifest m, ReadManifest(dir));
  VerifyReport r;
  std::set<std::string> listed{"manifest.json"};
  for (const auto& f : m.files) {
    listed.insert(f.path);
    ++r.files_checked;
    fs::path p = dir / f.path;
    std::error_code ec;
    if (!fs::exists(p, ec)) {
      r.problems.push_back({f.path, "missing"});
      continue;
    }
    uint64_t size = fs::file_size(p, ec);
    if (size != f.size_bytes) {
      r.problems.push_back({f.path, "size " + std::to_string(size) + " bytes, manifest says " + std::to_string(f.size_bytes)});
      continue;
    }
    auto sha = Sha256File(p);
    if (!sha.ok()) {
      r.problems.push_back({f.path, sha.status().message()});
    } else if (*sha != f.sha256) {
      r.problems.push_back({f.path, "corrupted: sha256 " + *sha + ", manifest says " + f.sha256});
    }
  }
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::string rel = fs::relative(entry.path(), dir).string();
    if (!listed.count(rel)) r.problems.push_back({rel, "not listed in the manifest"});
  }
  return r;
}

std::vector<fs::path> ListSessions(const fs::path& root) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& e : fs::directory_iterator(root)) {
    std::string n = e.path().filename().string();
    if (e.is_directory() && !n.empty() && n[0] != '.' && fs::exists(e.path() / "manifest.json")) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

Result<std::vector<std::string>> RemoveUnfinishedSessionWrites(const fs::path& root) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return removed;
  for (const auto& e : fs::directory_iterator(root, ec)) {
    const std::string n = e.path().filename().string();
    if (!e.is_directory() || n.size() < 6 || n[0] != '.' || !n.ends_with(".tmp")) continue;
    fs::remove_all(e.path(), ec);
    if (ec) return IoError("cannot remove the unfinished session write " + e.path().string() + ": " + ec.message());
    removed.push_back(n.substr(1, n.size() - 5));
  }
  if (ec) return IoError("cannot list the session store " + root.string() + ": " + ec.message());
  std::sort(removed.begin(), removed.end());
  return removed;
}

}  // namespace hair
