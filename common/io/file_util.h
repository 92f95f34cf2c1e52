// Whole-file reads and writes with fsync, directory sync and SHA-256 (OpenSSL).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair {

namespace fs = std::filesystem;

Result<std::vector<uint8_t>> ReadFileBytes(const fs::path& path);
Result<std::string> ReadFileText(const fs::path& path);
// Writes, then fsyncs the file. Reports a full disk or a read-only folder by name.
Status WriteFileSynced(const fs::path& path, std::span<const uint8_t> bytes);
Status WriteFileSynced(const fs::path& path, const std::string& text);
// Writes to "<path>.tmp", fsyncs, renames over path, fsyncs the folder.
Status WriteFileAtomic(const fs::path& path, std::span<const uint8_t> bytes);
Status WriteFileAtomic(const fs::path& path, const std::string& text);
Status SyncDirectory(const fs::path& dir);
std::string Sha256Hex(std::span<const uint8_t> bytes);
Result<std::string> Sha256File(const fs::path& path);

// root / relative, where relative is not absolute and the path, with ".." and every symlink on
// it resolved, stays inside root (itself resolved). The errors name `what` ("session", "file")
// and the folder. The path need not exist.
Result<fs::path> PathInside(const fs::path& root, const std::string& relative, const std::string& what);

}  // namespace hair
