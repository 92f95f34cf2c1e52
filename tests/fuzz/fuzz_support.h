// What the fuzz targets share: a check that turns a broken property into a finding, and a
// scratch file for the readers that take a path.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

namespace hair::fuzz {

// A property every accepted input must keep; libFuzzer reports the abort with its input.
#define HAIR_FUZZ_CHECK(cond, what)                                                      \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: fuzz check failed: %s: %s\n", __FILE__, __LINE__, #cond, \
                   std::string(what).c_str());                                           \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

// This process's scratch folder (under $TMPDIR or /tmp), made on first use and removed at exit.
inline std::filesystem::path ScratchDirPath() { return std::filesystem::temp_directory_path() / ("hair-fuzz-" + std::to_string(getpid())); }
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::create_directories(ScratchDirPath());
    // By path, not through `dir`: this handler runs after `dir` is destroyed.
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(ScratchDirPath(), ec);
    });
    return ScratchDirPath();
  }();
  return dir;
}

// Writes bytes to ScratchDir()/name and returns its path.
inline std::filesystem::path WriteScratchFile(const std::string& name, std::span<const uint8_t> bytes) {
  std::filesystem::path p = ScratchDir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  HAIR_FUZZ_CHECK(out.good(), "cannot write " + p.string());
  return p;
}

// The message targets' input as frames: each a little-endian u16 length and its bytes, the
// last one cut to what is left; at most max_frames.
inline std::vector<std::string> SplitFrames(const uint8_t* data, size_t size, size_t max_frames) {
  std::vector<std::string> frames;
  for (size_t at = 0; at < size && frames.size() < max_frames;) {
    size_t n = at + 2 <= size ? size_t(data[at]) | size_t(data[at + 1]) << 8 : 0;
    at = std::min(size, at + 2);
    n = std::min(n, size - at);
    frames.emplace_back(reinterpret_cast<const char*>(data + at), n);
    at += n;
  }
  return frames;
}

}  // namespace hair::fuzz
