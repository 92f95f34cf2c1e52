#include "common/io/ply.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/io/file_util.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

TEST(Ply, BinaryRoundTripWithColourAndNormals) {
  testing::ScopedTempDir tmp;
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.points.emplace_back(0.01f * i, -0.5f, 1.0f + 0.001f * i);
    c.colors.push_back({uint8_t(i), 10, 200});
    c.normals.emplace_back(0, 0, 1);
  }
  ASSERT_TRUE(WritePly(tmp.path() / "c.ply", c).ok());
  auto r = ReadPly(tmp.path() / "c.ply");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->cloud.size(), 100u);
  EXPECT_EQ(r->cloud.points[42], c.points[42]);
  EXPECT_EQ(r->cloud.colors[42], c.colors[42]);
  EXPECT_EQ(r->cloud.normals[42], c.normals[42]);
  auto size = fs::file_size(tmp.path() / "c.ply");
  EXPECT_GT(size, 100u * 27u);  // 27 bytes a vertex plus the header
}

TEST(Ply, AsciiMeshIsRead) {
  testing::ScopedTempDir tmp;
  std::ofstream(tmp.path() / "m.ply") << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                                         "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                         "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  auto r = ReadPly(tmp.path() / "m.ply");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->cloud.size(), 4u);
  ASSERT_EQ(r->triangles.size(), 2u);  // the quad is fanned
}

TEST(Ply, TruncatedAndForeignFilesAreRefused) {
  testing::ScopedTempDir tmp;
  PointCloud c;
  for (int i = 0; i < 10; ++i) c.points.emplace_back(i, i, i);
  ASSERT_TRUE(WritePly(tmp.path() / "c.ply", c).ok());
  auto bytes = ReadFileBytes(tmp.path() / "c.ply");
  bytes->resize(bytes->size() - 5);
  ASSERT_TRUE(WriteFileSynced(tmp.path() / "t.ply", *bytes).ok());
  auto r = ReadPly(tmp.path() / "t.ply");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos) << r.status().ToString();
  std::ofstream(tmp.path() / "x.ply") << "not a ply";
  EXPECT_FALSE(ReadPly(tmp.path() / "x.ply").ok());
}

}  // namespace
}  // namespace hair
