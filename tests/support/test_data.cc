#include "tests/support/test_data.h"

#include <cstdlib>
#include <random>
#include <vector>

namespace hair::testing {

namespace fs = std::filesystem;

namespace {

// $HAIR_TEST_DATA, or empty when it is unset or empty.
fs::path EnvTestData() {
  const char* env = std::getenv("HAIR_TEST_DATA");
  return env && *env ? fs::path(env) : fs::path();
}

// The folders TestDataFile searches, in order.
std::vector<fs::path> SearchPath() {
  const fs::path env = EnvTestData();
  std::vector<fs::path> dirs;
  if (!env.empty()) dirs.push_back(env);
  dirs.push_back(ShippedTestDataDir());
  if (env.empty()) dirs.push_back(HAIR_DEFAULT_TEST_DATA);
  return dirs;
}

}  // namespace

fs::path ShippedTestDataDir() { return fs::path(HAIR_SOURCE_DIR) / "tests" / "data"; }

fs::path TestDataDir() {
  const fs::path env = EnvTestData();
  fs::path p = env.empty() ? fs::path(HAIR_DEFAULT_TEST_DATA) : env;
  std::error_code ec;
  return fs::is_directory(p, ec) ? p : fs::path();
}

fs::path TestDataFile(const std::string& relative) {
  std::error_code ec;
  for (const fs::path& d : SearchPath())
    if (fs::exists(d / relative, ec)) return d / relative;
  return {};
}

std::string TestDataMissing(const std::string& relative) {
  std::string searched;
  for (const fs::path& d : SearchPath()) searched += (searched.empty() ? "" : ", ") + d.string();
  const fs::path folder = *fs::path(relative).begin();
  std::error_code ec;
  if (fs::is_directory(ShippedTestDataDir() / folder, ec))
    return "real test data " + relative + " not found (searched " + searched + "); it ships in tests/data/" + folder.string() +
           ": is the checkout complete?";
  return "real test data " + relative + " not found (searched " + searched +
         "); it is not shipped with the project (see tests/data/README.md): set HAIR_TEST_DATA to a folder that holds it "
         "(default: ../shared/data beside the checkout)";
}

ScopedTempDir::ScopedTempDir(const std::string& prefix) {
  std::random_device rd;
  path_ = fs::temp_directory_path() / (prefix + "-" + std::to_string(rd()) + std::to_string(rd()));
  fs::create_directories(path_);
}

ScopedTempDir::~ScopedTempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

fs::path BuiltTool(const std::string& relative) { return fs::path(HAIR_BINARY_DIR) / relative; }

fs::path FixtureSimTool() {
  if (const char* v = std::getenv("HAIR_TEST_FIXTURE_SIM"); v && *v) return fs::path(v);
  return BuiltTool("server/tools/hair-sim");
}

}  // namespace hair::testing
