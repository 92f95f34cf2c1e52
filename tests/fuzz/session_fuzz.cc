// Fuzz target: the session manifest (common/io/session_store.h ManifestFromJson) and
// `hair-session verify` (VerifySession) on a session folder holding that manifest.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/io/session_store.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto manifest = hair::ManifestFromJson(text, "manifest.json");
  if (manifest.ok()) {
    for (const auto& f : manifest->files) {
      const std::filesystem::path p(f.path);
      HAIR_FUZZ_CHECK(!p.empty() && p.is_relative() && p.lexically_normal().string().rfind("..", 0) != 0,
                      "a manifest naming a file outside its session was accepted: " + f.path);
    }
    // What the server writes reads back the same.
    const std::string json = hair::ManifestToJson(*manifest);
    auto again = hair::ManifestFromJson(json, "manifest.json");
    HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
    HAIR_FUZZ_CHECK(hair::ManifestToJson(*again) == json, "manifest changed on a second read");
  }
  // hair-session verify on a session of two files, one listed in the seed manifests.
  static const std::filesystem::path session = [] {
    std::filesystem::path dir = hair::fuzz::ScratchDir() / "session";
    std::filesystem::create_directories(dir / "station-1");
    const std::string depth = "depth bytes";
    hair::fuzz::WriteScratchFile("session/station-1/depth.png", {reinterpret_cast<const uint8_t*>(depth.data()), depth.size()});
    hair::fuzz::WriteScratchFile("session/station-1/device.json", {reinterpret_cast<const uint8_t*>("{}"), 2});
    return dir;
  }();
  hair::fuzz::WriteScratchFile("session/manifest.json", {data, size});
  auto report = hair::VerifySession(session);
  HAIR_FUZZ_CHECK(report.ok() == manifest.ok(), "verify and the manifest reader disagree on whether the manifest reads");
  if (report.ok()) HAIR_FUZZ_CHECK(report->files_checked == int(manifest->files.size()), "verify skipped files");
  return 0;
}
