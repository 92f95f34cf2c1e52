// The images around a Blender render (issue 14 item 3): the hair silhouette read from a
// transparent-film render, the DSLR's lens distortion put onto a pinhole render so that it lies
// over its photo, a mask brought to the render's size, and the renders side by side.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// A grey mask (0 or 255), row-major.
struct GrayMask {
  int width = 0, height = 0;
  std::vector<uint8_t> data;
};

// The pixels of an RGBA PNG whose alpha is >= threshold (0..255). Error: no alpha channel.
Result<GrayMask> ReadAlphaMask(const std::filesystem::path& png, int threshold = 128);

// A mask PNG (non-zero inside) at width x height: area-averaged, inside where half or more of the
// covered area is.
Result<GrayMask> ReadMaskResized(const std::filesystem::path& png, int width, int height);

// Rewrites a pinhole render (any channels) as the distorted camera `k` (at the render's size,
// OpenCV's 5-parameter model) would have seen it: out(u) = in(undistort(u)). Nothing to do when
// k has no distortion. The file is rewritten atomically.
Status DistortRenderFile(const std::filesystem::path& png, const Intrinsics& k);

// The sums of the photo's R, G, B over the mask's pixels (the mask brought to the photo's size
// by nearest neighbour), and how many pixels that is. The photo (JPEG or PNG) is decoded at
// 1/reduce of its size (1, 2, 4 or 8: JPEG decodes that much faster). Errors: unreadable files.
struct MaskedColorSum {
  std::array<double, 3> rgb{0, 0, 0};
  size_t pixels = 0;
};
Result<MaskedColorSum> SumColorInMask(const std::filesystem::path& photo, const std::filesystem::path& mask_png, int reduce = 4);

// The images left to right, each scaled to the first one's height, gap_px of white between.
Status WriteSideBySide(const std::vector<std::filesystem::path>& pngs, const std::filesystem::path& out, int gap_px = 8);

}  // namespace hair
