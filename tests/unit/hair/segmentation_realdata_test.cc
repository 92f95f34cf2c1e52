// 2D hair segmentation on real portraits (Figaro1k, ../shared/data/photos): the default with a
// head box from FindHeadBox, as `hair-strands segment` runs it on a photo without a box.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "server/eval/mask_metrics.h"
#include "server/hair/segmentation.h"
#include "tests/support/test_data.h"

namespace hair::strands {
namespace {

constexpr const char* kCascade = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";
const char* const kPhotos[] = {"figaro_00001", "figaro_00004", "figaro_00152", "figaro_00155", "figaro_00301", "figaro_00304", "figaro_00451"};

// Measured when written (2026-12-16): IoU 0.99, 0.60, 0.74, 0.89, 0.91, 0.00, 0.00 (00304: the
// cascade takes a patch of shoulder for a face; 00451: a close-up of kinky hair filling the
// photo, no backdrop to seed from); with the strand reach 0.98, 0.62, 0.96, 0.89, 0.92, 0, 0.
// Since a face whose box holds little of the hair-like texture is doubtful (00304) and kinky hair
// is seeded by its texture (00451): 0.98, 0.62, 0.96, 0.89, 0.92, 0.91, 0.93, mean 0.886. With the
// edge snap (2026-12-25): 0.985, 0.611, 0.963, 0.893, 0.917, 0.920, 0.924, mean 0.888. The
// bounds ask for that much, less a margin: at least 6 of the 7 photos at IoU >= 0.8, a mean of
// 0.8, and each of the two fixes on its photo (the thesis's method on the same boxes means 0.54).
TEST(SegmentationRealdataTest, DefaultWithFindHeadBoxOnFigaroPhotos) {
  const auto first = testing::TestDataFile(std::string("photos/") + kPhotos[0] + ".jpg");
  if (first.empty()) GTEST_SKIP() << testing::TestDataMissing(std::string("photos/") + kPhotos[0] + ".jpg");
  std::ifstream cf(kCascade);
  if (!cf) GTEST_SKIP() << kCascade << " is missing: install Debian's opencv-data";
  std::stringstream xml;
  xml << cf.rdbuf();
  int good = 0;
  double sum = 0;
  for (const char* name : kPhotos) {
    const auto jpg = testing::TestDataFile(std::string("photos/") + name + ".jpg");
    const auto pbm = testing::TestDataFile(std::string("photos/") + name + "-mask.pbm");
    ASSERT_FALSE(jpg.empty() || pbm.empty()) << name;
    auto bytes = ReadFileBytes(jpg);
    ASSERT_TRUE(bytes.ok());
    auto photo = DecodeColor(*bytes);
    ASSERT_TRUE(photo.ok()) << photo.status().ToString();
    auto mask_bytes = ReadFileBytes(pbm);
    ASSERT_TRUE(mask_bytes.ok());
    int tw = 0, th = 0;
    auto truth = DecodeGray(*mask_bytes, &tw, &th);
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    auto box = FindHeadBox({}, *photo, xml.str());
    ASSERT_TRUE(box.ok()) << box.status().ToString();
    EXPECT_FALSE(box->message.empty());
    EXPECT_FALSE(box->box.empty()) << name;
    auto seg = SegmentHair({}, *photo, {box->box, {}});
    ASSERT_TRUE(seg.ok()) << name << ": " << seg.status().ToString();
    ASSERT_EQ(seg->mask.width, photo->width);
    auto score = eval::ScoreMask(seg->mask.data, seg->mask.width, seg->mask.height, *truth, tw, th);
    ASSERT_TRUE(score.ok()) << score.status().ToString();
    std::printf("%s: IoU %.3f, precision %.3f, recall %.3f; %s; %s\n", name, score->iou, score->precision, score->recall, box->message.c_str(),
                seg->summary.BriefReport().c_str());
    good += score->iou >= 0.8;
    sum += score->iou;
    const std::string n = name;
    if (n == "figaro_00304") {
      EXPECT_TRUE(box->face_doubtful) << box->message;
      EXPECT_GE(score->iou, 0.8) << n;
    }
    if (n == "figaro_00451") {
      EXPECT_TRUE(seg->summary.texture_seeds) << seg->summary.message;
      EXPECT_GE(score->iou, 0.8) << n;
    }
    if (n == "figaro_00001" || n == "figaro_00152") {
      EXPECT_FALSE(seg->summary.texture_seeds) << n << ": straight and wavy hair is oriented";
    }
  }
  std::printf("mean IoU %.3f, %d of %zu photos at 0.8 or more\n", sum / std::size(kPhotos), good, std::size(kPhotos));
  EXPECT_GE(good, 6);
  EXPECT_GE(sum / std::size(kPhotos), 0.8);
}

}  // namespace
}  // namespace hair::strands
