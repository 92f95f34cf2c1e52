// The realism statistics on real hair photos (Figaro1k, ../shared/data/photos): the figures the
// data's README lists for them, which is how we know the method is read as it was meant.
#include <gtest/gtest.h>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "server/eval/realism.h"
#include "tests/support/test_data.h"

namespace hair::eval {
namespace {

struct Known {
  const char* name;
  double median_coherence, luminance_spread, fine_contrast;
};

// ../shared/data/README.md, photos/, in the order listed there.
constexpr Known kPhotos[] = {
    {"figaro_00001", 0.91, 0.74, 0.108}, {"figaro_00004", 0.77, 3.00, 0.219}, {"figaro_00152", 0.87, 1.38, 0.152},
    {"figaro_00155", 0.89, 0.97, 0.137}, {"figaro_00301", 0.41, 3.92, 0.536}, {"figaro_00304", 0.58, 1.86, 0.282},
    {"figaro_00451", 0.25, 1.04, 0.218},
};

// Tolerances: the README rounds coherence to 0.01 and the others to 2 or 3 digits, and a JPEG
// decoder or percentile rule that differs moves spread and fine contrast by about 1 %. Misreadings
// of the method fail: no erosion puts 00301's spread at 5.0, measuring at 800 px moves most
// coherence medians by 0.03 to 0.14, a tensor sigma of 2 px moves 00301's by 0.12.
TEST(MeasureHairRealism, ReproducesTheKnownFiguresOfRealPhotos) {
  for (const Known& k : kPhotos) {
    const std::string jpg = std::string("photos/") + k.name + ".jpg", pbm = std::string("photos/") + k.name + "-mask.pbm";
    const auto image_path = testing::TestDataFile(jpg), mask_path = testing::TestDataFile(pbm);
    if (image_path.empty() || mask_path.empty()) GTEST_SKIP() << testing::TestDataMissing(image_path.empty() ? jpg : pbm);
    auto image_bytes = ReadFileBytes(image_path);
    auto mask_bytes = ReadFileBytes(mask_path);
    ASSERT_TRUE(image_bytes.ok() && mask_bytes.ok());
    auto image = DecodeColor(*image_bytes);
    ASSERT_TRUE(image.ok()) << image.status().ToString();
    int w = 0, h = 0;
    auto mask = DecodeGray(*mask_bytes, &w, &h);
    ASSERT_TRUE(mask.ok()) << mask.status().ToString();
    ASSERT_EQ(w, image->width);
    ASSERT_EQ(h, image->height);
    auto r = MeasureHairRealism({}, *image, *mask);
    ASSERT_TRUE(r.ok()) << k.name << ": " << r.status().ToString();
    SCOPED_TRACE(k.name);
    EXPECT_NEAR(r->median_coherence, k.median_coherence, 0.02);
    EXPECT_NEAR(r->luminance_spread, k.luminance_spread, 0.03 * k.luminance_spread);
    EXPECT_NEAR(r->fine_contrast, k.fine_contrast, 0.03 * k.fine_contrast);
    EXPECT_GT(r->pixels, 50000);  // a 400 px wide mask holds tens of thousands of hair pixels
  }
}

}  // namespace
}  // namespace hair::eval
