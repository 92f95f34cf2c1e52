#include "server/export/point_cloud_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace hair {
namespace {

class PcdFile : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& text) {
    std::ofstream(path_, std::ios::binary) << text;
    return path_;
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::filesystem::path path_ = std::filesystem::temp_directory_path() / ("hair_pcd_test_" + std::to_string(::getpid()) + ".pcd");
};

std::string Header(const std::string& fields, const std::string& size, const std::string& type, const std::string& count, int points,
                   const std::string& data = "ascii") {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA " + data + "\n";
}

TEST_F(PcdFile, ReadsPointsNormalsAndPackedColour) {
  // rgb packed as PCL does: 0x00RRGGBB in a float's bits; here as U.
  const std::string text = Header("x y z rgb normal_x normal_y normal_z", "4 4 4 4 4 4 4", "F F F U F F F", "1 1 1 1 1 1 1", 2) +
                           "0.1 0.2 0.3 " + std::to_string(0x102030) + " 0 0 1\n0.4 0.5 0.6 " + std::to_string(0xff0080) + " 0 1 0\n";
  auto c = ReadPointCloudFile(Write(text));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->size(), 2u);
  EXPECT_FLOAT_EQ(c->points[1].y(), 0.5f);
  ASSERT_EQ(c->normals.size(), 2u);
  EXPECT_FLOAT_EQ(c->normals[0].z(), 1.f);
  ASSERT_EQ(c->colors.size(), 2u);
  EXPECT_EQ(c->colors[0], (std::array<uint8_t, 3>{0x10, 0x20, 0x30}));
  EXPECT_EQ(c->colors[1], (std::array<uint8_t, 3>{0xff, 0x00, 0x80}));
}

TEST_F(PcdFile, BinaryBodyIsReadFieldByField) {
  std::string text = Header("x y z", "4 4 4", "F F F", "1 1 1", 2, "binary");
  for (float v : {1.f, 2.f, 3.f, 4.f, 5.f, 6.f}) text.append(reinterpret_cast<const char*>(&v), 4);
  auto c = ReadPointCloudFile(Write(text));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->size(), 2u);
  EXPECT_FLOAT_EQ(c->points[1].x(), 4.f);
  EXPECT_TRUE(c->normals.empty());
}

// Each malformed header is refused with a message that names what is wrong, before PCL reads it.
TEST_F(PcdFile, AMalformedHeaderIsRefusedNamingWhatIsWrong) {
  const std::string body = "1.0 2.0 3.0\n4.0 5.0 6.0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {Header("x y z", "4 4", "F F F", "1 1 1", 2) + body, "one SIZE, TYPE"},
      {Header("x y z", "4 4 1", "F F F", "1 1 1", 2) + body, "TYPE 'F' and SIZE 1"},
      {Header("x y z", "4 4 4", "F F Q", "1 1 1", 2) + body, "TYPE 'Q'"},
      {Header("x y z", "4 4 4", "F F F", "1 2 1", 2) + body, "has 3 values; the header declares 4"},
      {Header("x y z", "4 4 4", "F F F", "1 0 1", 2) + body, "COUNT value '0'"},
      {Header("x y x", "4 4 4", "F F F", "1 1 1", 2) + body, "'x' is declared twice"},
      {Header("x y z", "4 4 4", "F F F", "1 1 1", 3) + body, "ends after 2 of its 3 points"},
      {Header("x y z", "4 4 4", "F F F", "1 1 1", 2, "binary") + "0123", "more than its 4 bytes of binary"},
      {Header("x y z", "4 4 4", "F F F", "1 1 1", 2).replace(0, 0, "COUNTS 1 1 1\n") + body, "starts with no PCD key"},
      {"VERSION 0.7\nFIELDS x y z\n", "no DATA line"},
  };
  for (const auto& [text, expected] : cases) {
    auto c = ReadPointCloudFile(Write(text));
    ASSERT_FALSE(c.ok()) << "accepted:\n" << text;
    EXPECT_NE(c.status().message().find(expected), std::string::npos) << c.status().ToString() << "\nexpected: " << expected;
    EXPECT_NE(c.status().message().find(path_.string()), std::string::npos) << "the message names the file";
  }
}

}  // namespace
}  // namespace hair
