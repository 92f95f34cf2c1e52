#include "common/io/session_store.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/io/file_util.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

std::vector<uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

fs::path WriteSample(const fs::path& root, const std::string& label) {
  auto name = SessionFolderName(1765650000000000000LL, label);
  EXPECT_TRUE(name.ok());
  auto w = SessionWriter::Begin(root, *name);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_TRUE(w->AddFile("station-1/depth.png", Bytes("depth bytes")).ok());
  EXPECT_TRUE(w->AddFile("station-2/dslr.jpg", Bytes("jpeg bytes")).ok());
  SessionManifest m;
  m.capture_id = "cap-1";
  m.label = label;
  m.stations = {{1, true, "", 0.1, 4.0, {4.0}, 1, {1000}, {5000000}}, {2, true, "", -0.2, 3.0, {3.0}, 1, {}, {}}};
  auto dir = w->Commit(m);
  EXPECT_TRUE(dir.ok()) << dir.status().ToString();
  return *dir;
}

TEST(SessionStore, CommitWritesManifestWithSha256AndVerifies) {
  testing::ScopedTempDir tmp;
  fs::path dir = WriteSample(tmp.path(), "wig-a");
  EXPECT_EQ(dir.filename().string(), "20251213T182000Z-wig-a");
  auto m = ReadManifest(dir);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->files.size(), 2u);
  EXPECT_EQ(m->files[0].sha256, Sha256Hex(Bytes("depth bytes")));
  EXPECT_EQ(m->files[0].size_bytes, 11u);
  auto r = VerifySession(dir);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->ok()) << r->BriefReport();
  EXPECT_EQ(r->files_checked, 2);
  // No temporary folder is left behind.
  EXPECT_EQ(ListSessions(tmp.path()).size(), 1u);
  for (const auto& e : fs::directory_iterator(tmp.path())) EXPECT_NE(e.path().filename().string()[0], '.');
}

TEST(SessionStore, Sha256OfAKnownString) { EXPECT_EQ(Sha256Hex(Bytes("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"); }

TEST(SessionStore, VerifyNamesTheCorruptedTheMissingAndTheUnlistedFile) {
  testing::ScopedTempDir tmp;
  fs::path dir = WriteSample(tmp.path(), "wig-b");
  {
    std::fstream f(dir / "station-1/depth.png", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(3);
    f.put('X');  // same size, different bytes
  }
  fs::remove(dir / "station-2/dslr.jpg");
  std::ofstream(dir / "station-2/stray.txt") << "x";
  auto r = VerifySession(dir);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->problems.size(), 3u) << r->BriefReport();
  EXPECT_EQ(r->problems[0].path, "station-1/depth.png");
  EXPECT_NE(r->problems[0].what.find("corrupted"), std::string::npos);
  EXPECT_EQ(r->problems[1].path, "station-2/dslr.jpg");
  EXPECT_EQ(r->problems[1].what, "missing");
  EXPECT_EQ(r->problems[2].path, "station-2/stray.txt");
}

TEST(SessionStore, AbandonedWriterLeavesNothing) {
  testing::ScopedTempDir tmp;
  {
    auto w = SessionWriter::Begin(tmp.path(), "20260101T000000Z-x");
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w->AddFile("station-1/depth.png", Bytes("partial")).ok());
  }
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

TEST(SessionStore, TheWriteOfAKilledProcessIsRemovedAndFinishedSessionsAreKept) {
  testing::ScopedTempDir tmp;
  fs::path kept = WriteSample(tmp.path(), "kept");
  // What a writer leaves when its process dies before Commit: no destructor ran.
  fs::create_directories(tmp.path() / ".20260101T000000Z-killed.tmp" / "station-1");
  std::ofstream(tmp.path() / ".20260101T000000Z-killed.tmp" / "station-1" / "depth.png") << "half";
  std::ofstream(tmp.path() / ".hidden-note") << "not a session write";
  auto removed = RemoveUnfinishedSessionWrites(tmp.path());
  ASSERT_TRUE(removed.ok()) << removed.status().ToString();
  ASSERT_EQ(removed->size(), 1u);
  EXPECT_EQ((*removed)[0], "20260101T000000Z-killed");
  EXPECT_FALSE(fs::exists(tmp.path() / ".20260101T000000Z-killed.tmp"));
  EXPECT_TRUE(fs::exists(tmp.path() / ".hidden-note"));
  auto v = VerifySession(kept);
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  // A store that does not exist yet has nothing to remove.
  auto none = RemoveUnfinishedSessionWrites(tmp.path() / "not-yet");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(SessionStore, RefusesToOverwriteAndBadPaths) {
  testing::ScopedTempDir tmp;
  fs::path dir = WriteSample(tmp.path(), "wig-c");
  auto again = SessionWriter::Begin(tmp.path(), dir.filename().string());
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find("already exists"), std::string::npos);
  auto w = SessionWriter::Begin(tmp.path(), "20260101T000000Z-y");
  ASSERT_TRUE(w.ok());
  EXPECT_FALSE(w->AddFile("../escape.txt", Bytes("x")).ok());
  EXPECT_FALSE(w->AddFile("manifest.json", Bytes("x")).ok());
  EXPECT_FALSE(SessionFolderName(0, "bad label!").ok());
  EXPECT_FALSE(SessionFolderName(0, "").ok());
}

TEST(SessionStore, MalformedManifestIsAClearError) {
  testing::ScopedTempDir tmp;
  fs::path dir = WriteSample(tmp.path(), "wig-d");
  std::ofstream(dir / "manifest.json") << "{\"format_version\": 1, \"capture_id\": 5";
  auto r = ReadManifest(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("manifest.json"), std::string::npos);
  auto missing = ReadManifest(tmp.path() / "nope");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

TEST(FileUtil, FullDiskIsReportedByName) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full is not available on this machine";
  Status s = WriteFileSynced("/dev/full", std::string(100000, 'x'));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("disk is full"), std::string::npos) << s.ToString();
}

TEST(FileUtil, PathInsideRefusesDotDotAbsolutePathsAndSymlinksThatLeave) {
  testing::ScopedTempDir tmp("hair-path-inside");
  const fs::path root = tmp.path() / "store", outside = tmp.path() / "elsewhere";
  fs::create_directories(root / "a");
  fs::create_directories(outside);
  fs::create_directory_symlink(outside, root / "link-out");
  fs::create_directory_symlink(root / "a", root / "link-in");
  auto inside = PathInside(root, "a/b.json", "file");
  ASSERT_TRUE(inside.ok()) << inside.status().ToString();
  EXPECT_EQ(*inside, root / "a/b.json");
  EXPECT_TRUE(PathInside(root, "not-yet", "session").ok()) << "a path need not exist";
  EXPECT_TRUE(PathInside(root, "link-in/x", "file").ok()) << "a symlink that stays inside is fine";
  for (const std::string bad : {"..", "../elsewhere", "a/../../elsewhere/x", "link-out", "link-out/x", ".", ""}) {
    auto r = PathInside(root, bad, "session");
    ASSERT_FALSE(r.ok()) << "'" << bad << "' was let through";
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("session '" + bad + "'"), std::string::npos) << r.status().message();
  }
  auto absolute = PathInside(root, outside.string(), "file");
  ASSERT_FALSE(absolute.ok());
  EXPECT_NE(absolute.status().message().find("not an absolute path"), std::string::npos) << absolute.status().message();
  EXPECT_NE(PathInside(root, "link-out/x", "file").status().message().find("resolves to " + (fs::canonical(outside) / "x").string()),
            std::string::npos);
}

}  // namespace
}  // namespace hair
