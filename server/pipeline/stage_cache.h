// hair-reconstruct's stage cache (issue 14): a stage's key is the sha256 of its inputs, its
// options and the key of the stage before it; DIR/.cache/<stage>.json holds the key and the
// sha256 of every file the stage wrote, so a rerun can tell which stages it may reuse.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::pipeline {

// The sha256 (hex) of {"stage", "upstream", "inputs", "options"} as canonical JSON (keys sorted,
// no spaces): the same inputs and options give the same key on every run and machine, and a
// change in any of them, or in the stage before, gives another. `inputs` holds the sha256 of the
// files the stage reads that no upstream key covers; `options` the stage's options.
std::string StageCacheKey(const std::string& stage, const std::string& upstream_key, const nlohmann::json& inputs, const nlohmann::json& options);

struct CachedOutput {
  std::string path;  // relative to the reconstruction folder
  std::string sha256;
  uint64_t size_bytes = 0;
};

// DIR/.cache/<stage>.json.
struct StageCacheEntry {
  std::string stage;
  std::string key;
  std::vector<CachedOutput> outputs;
  nlohmann::json summary;   // the stage's own summary, as it wrote it
  std::string termination;  // the stage's, "converged", ...
  std::string message;
  double time_s = 0;  // the time the stage took when it ran
  std::string created_utc;
};

std::filesystem::path StageCachePath(const std::filesystem::path& out_dir, const std::string& stage);
// The entry, or NotFound when there is none; a damaged entry is DataLoss (the caller reruns).
Result<StageCacheEntry> ReadStageCache(const std::filesystem::path& out_dir, const std::string& stage);
Status WriteStageCache(const std::filesystem::path& out_dir, const StageCacheEntry& entry);

// Empty when every output is in out_dir with its recorded size and sha256; else what is not
// ("strands.hair: missing", "fused.ply: sha256 differs from the cache").
std::string CheckCachedOutputs(const std::filesystem::path& out_dir, const StageCacheEntry& entry);

// The sha256 of every regular file under `dir` (recursively), as a sorted {relative path: sha256}
// object: the input hash of a folder such as the simulator's truth.
Result<nlohmann::json> HashFolder(const std::filesystem::path& dir);

}  // namespace hair::pipeline
