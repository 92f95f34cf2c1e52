// Test support: where the shared real data is, fresh temporary folders, and the built tools.
#pragma once

#include <filesystem>
#include <string>

namespace hair::testing {

// $HAIR_TEST_DATA, else ../shared/data beside the source tree. Empty when the folder is missing.
std::filesystem::path TestDataDir();
// Path of a file under the test data folder; empty when the folder or the file is missing.
std::filesystem::path TestDataFile(const std::string& relative);
// A new empty folder under the system temp folder, removed by the caller's ScopedTempDir.
class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& prefix = "hair-test");
  ~ScopedTempDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};
// Path of a tool built in this tree, e.g. "server/tools/hair-sim".
std::filesystem::path BuiltTool(const std::string& relative);

}  // namespace hair::testing
