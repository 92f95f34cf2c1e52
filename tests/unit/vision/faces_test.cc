// DetectFaces: what it refuses, with the caller's name in each error, and a blank image's answer.
#include "common/vision/faces.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace hair::vision {
namespace {

constexpr const char* kCascade = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

std::string ReadCascade() {
  std::ifstream in(kCascade);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(DetectFaces, TextThatIsNotACascadeIsAnErrorNamingTheCaller) {
  const std::vector<uint8_t> grey(64 * 48, 128);
  auto r = DetectFaces({}, "<opencv_storage><x>1</x></opencv_storage>", grey, 64, 48, "head box");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message().rfind("head box: ", 0), 0u) << r.status().message();
  EXPECT_NE(r.status().message().find("cascade"), std::string::npos) << r.status().message();
  auto garbage = DetectFaces({}, "not xml at all", grey, 64, 48, "face box");
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.status().message().rfind("face box: ", 0), 0u) << garbage.status().message();
}

TEST(DetectFaces, PixelsThatDoNotMatchTheSizeAndBadOptionsAreErrors) {
  const std::vector<uint8_t> grey(100, 0);
  auto r = DetectFaces({}, "", grey, 64, 48, "face box");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("64x48"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("got 100"), std::string::npos) << r.status().message();
  FaceDetectOptions o;
  o.scale_factor = 1.0;
  auto bad = DetectFaces(o, "", std::vector<uint8_t>(64 * 48, 0), 64, 48, "head box");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("scale_factor"), std::string::npos) << bad.status().message();
}

TEST(DetectFaces, ABlankImageHasNoFace) {
  ASSERT_TRUE(std::filesystem::exists(kCascade)) << kCascade << " (Debian opencv-data) is missing";
  const std::vector<uint8_t> grey(320 * 240, 90);
  auto r = DetectFaces({}, ReadCascade(), grey, 320, 240, "face box");
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->empty());
}

}  // namespace
}  // namespace hair::vision
