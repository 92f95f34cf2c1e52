// What the fuzz targets share: a check that turns a broken property into a finding, and a
// scratch file for the readers that take a path.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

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

}  // namespace hair::fuzz
