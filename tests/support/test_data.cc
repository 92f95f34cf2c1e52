#include "tests/support/test_data.h"

#include <cstdlib>
#include <random>

namespace hair::testing {

std::filesystem::path TestDataDir() {
  const char* env = std::getenv("HAIR_TEST_DATA");
  std::filesystem::path p = env && *env ? env : HAIR_DEFAULT_TEST_DATA;
  std::error_code ec;
  return std::filesystem::is_directory(p, ec) ? p : std::filesystem::path();
}

std::filesystem::path TestDataFile(const std::string& relative) {
  std::filesystem::path d = TestDataDir();
  if (d.empty()) return {};
  std::filesystem::path p = d / relative;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

ScopedTempDir::ScopedTempDir(const std::string& prefix) {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() / (prefix + "-" + std::to_string(rd()) + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

ScopedTempDir::~ScopedTempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path BuiltTool(const std::string& relative) { return std::filesystem::path(HAIR_BINARY_DIR) / relative; }

}  // namespace hair::testing
