#include "server/pipeline/stage_cache.h"

#include <algorithm>
#include <span>
#include <system_error>

#include "common/io/file_util.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

std::string StageCacheKey(const std::string& stage, const std::string& upstream_key, const json& inputs, const json& options) {
  // nlohmann::json keeps object keys sorted, so dump() is canonical.
  const std::string text = json{{"stage", stage}, {"upstream", upstream_key}, {"inputs", inputs}, {"options", options}}.dump();
  return Sha256Hex(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

fs::path StageCachePath(const fs::path& out_dir, const std::string& stage) { return out_dir / ".cache" / (stage + ".json"); }

Result<StageCacheEntry> ReadStageCache(const fs::path& out_dir, const std::string& stage) {
  const fs::path path = StageCachePath(out_dir, stage);
  std::error_code ec;
  if (!fs::exists(path, ec)) return NotFound(path.string() + ": no cache entry");
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  const json j = json::parse(text, nullptr, false);
  auto damaged = [&](const std::string& why) { return DataLoss(path.string() + ": " + why + "; expected a cache entry hair-reconstruct wrote"); };
  if (j.is_discarded() || !j.is_object()) return damaged("not JSON");
  StageCacheEntry e;
  try {
    e.stage = j.at("stage").get<std::string>();
    e.key = j.at("key").get<std::string>();
    for (const json& o : j.at("outputs")) e.outputs.push_back({o.at("path"), o.at("sha256"), o.at("size_bytes").get<uint64_t>()});
    e.summary = j.value("summary", json::object());
    e.termination = j.value("termination", "");
    e.message = j.value("message", "");
    e.time_s = j.value("time_s", 0.0);
    e.created_utc = j.value("created_utc", "");
  } catch (const json::exception& ex) {
    return damaged(ex.what());
  }
  if (e.stage != stage) return damaged("it is the entry of stage '" + e.stage + "'");
  return e;
}

Status WriteStageCache(const fs::path& out_dir, const StageCacheEntry& e) {
  json outputs = json::array();
  for (const CachedOutput& o : e.outputs) outputs.push_back({{"path", o.path}, {"sha256", o.sha256}, {"size_bytes", o.size_bytes}});
  const json j = {{"stage", e.stage},     {"key", e.key},       {"outputs", outputs},          {"summary", e.summary}, {"termination", e.termination},
                  {"message", e.message}, {"time_s", e.time_s}, {"created_utc", e.created_utc}};
  std::error_code ec;
  fs::create_directories(out_dir / ".cache", ec);
  if (ec) return IoError("cannot create " + (out_dir / ".cache").string() + ": " + ec.message());
  return WriteFileAtomic(StageCachePath(out_dir, e.stage), j.dump(2) + "\n");
}

std::string CheckCachedOutputs(const fs::path& out_dir, const StageCacheEntry& e) {
  for (const CachedOutput& o : e.outputs) {
    const fs::path p = out_dir / o.path;
    std::error_code ec;
    const auto size = fs::file_size(p, ec);
    if (ec) return o.path + ": missing";
    if (size != o.size_bytes) return o.path + ": size " + std::to_string(size) + " differs from the cache's " + std::to_string(o.size_bytes);
    auto sha = Sha256File(p);
    if (!sha.ok()) return o.path + ": " + sha.status().message();
    if (*sha != o.sha256) return o.path + ": sha256 differs from the cache";
  }
  return "";
}

Result<json> HashFolder(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFound(dir.string() + ": not a folder");
  std::vector<fs::path> files;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file()) files.push_back(it->path());
  if (ec) return IoError("cannot list " + dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  json out = json::object();
  for (const fs::path& f : files) {
    HAIR_ASSIGN_OR_RETURN(std::string sha, Sha256File(f));
    out[fs::relative(f, dir).generic_string()] = sha;
  }
  return out;
}

}  // namespace hair::pipeline
