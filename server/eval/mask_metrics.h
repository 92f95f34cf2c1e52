// How well a hair mask matches the truth (issue 13, segmentation): IoU, precision and recall.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "common/core/status.h"

namespace hair::eval {

struct MaskScore {
  double iou = 0;        // |A and T| / |A or T|; 1 when both are empty
  double precision = 0;  // |A and T| / |A|; 1 when A is empty
  double recall = 0;     // |A and T| / |T|; 1 when T is empty
  size_t true_positive = 0, false_positive = 0, false_negative = 0;
  size_t mask_pixels = 0, truth_pixels = 0;
};

// `mask` and `truth` are width x height bytes, row-major, non-zero = inside. Errors: either not
// of that size (each size named), or a size that is not positive.
Result<MaskScore> ScoreMask(std::span<const uint8_t> mask, std::span<const uint8_t> truth, int width, int height);

// The same for two masks that carry their own sizes: a mismatch is an error naming both.
Result<MaskScore> ScoreMask(std::span<const uint8_t> mask, int mask_width, int mask_height, std::span<const uint8_t> truth, int truth_width,
                            int truth_height);

}  // namespace hair::eval
