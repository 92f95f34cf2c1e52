// Test support: where the real third-party data is, fresh temporary folders, and the built tools.
//
// Real data lives in two places. The files whose licence allows it (kinect_frames/, bunny/,
// head/) ship with the project in tests/data, so a clone alone runs the tests that use them. The
// others (hair/, CC BY-NC; photos/, research use only) stay in the shared data folder beside the
// checkout, ../shared/data. $HAIR_TEST_DATA, when set, names the shared folder instead and is
// searched first, so it overrides the shipped copy of any file it holds.
#pragma once

#include <filesystem>
#include <string>

namespace hair::testing {

// tests/data of this source tree: the shipped third-party files.
std::filesystem::path ShippedTestDataDir();
// The shared data folder, for the files not shipped: $HAIR_TEST_DATA, else ../shared/data beside
// the source tree. Empty when the folder is missing.
std::filesystem::path TestDataDir();
// Path of a file (or folder) under the test data: $HAIR_TEST_DATA first when set, then tests/data,
// then (with $HAIR_TEST_DATA unset) ../shared/data. Empty when none holds it.
std::filesystem::path TestDataFile(const std::string& relative);
// Why TestDataFile(relative) is empty, for GTEST_SKIP(): the folders searched and how to supply it.
std::string TestDataMissing(const std::string& relative);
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
// hair-sim for a test that needs its sessions only as input data: $HAIR_TEST_FIXTURE_SIM when
// set, else this tree's. deploy/run-tests.sh --sanitize sets it to the plain build's, where a
// sanitized renderer would spend most of an hour on a calibration's 16 sessions of DSLR stills;
// the renderer itself runs sanitized in the simulator's own tests.
std::filesystem::path FixtureSimTool();

}  // namespace hair::testing
