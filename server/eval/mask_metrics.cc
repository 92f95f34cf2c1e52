#include "server/eval/mask_metrics.h"

#include <string>

namespace hair::eval {
namespace {

std::string Size(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

Result<MaskScore> ScoreMask(std::span<const uint8_t> mask, int mw, int mh, std::span<const uint8_t> truth, int tw, int th) {
  if (mw != tw || mh != th) return InvalidArgument("mask score: the mask is " + Size(mw, mh) + ", the truth " + Size(tw, th) + "; expected one size");
  return ScoreMask(mask, truth, mw, mh);
}

Result<MaskScore> ScoreMask(std::span<const uint8_t> mask, std::span<const uint8_t> truth, int width, int height) {
  if (width <= 0 || height <= 0) return InvalidArgument("mask score: the size " + Size(width, height) + " is not positive");
  const size_t n = size_t(width) * size_t(height);
  if (mask.size() != n || truth.size() != n)
    return InvalidArgument("mask score: " + Size(width, height) + " needs " + std::to_string(n) + " bytes, the mask has " +
                           std::to_string(mask.size()) + " and the truth " + std::to_string(truth.size()));
  MaskScore s;
  for (size_t i = 0; i < n; ++i) {
    const bool a = mask[i] != 0, t = truth[i] != 0;
    s.true_positive += a && t;
    s.false_positive += a && !t;
    s.false_negative += !a && t;
  }
  s.mask_pixels = s.true_positive + s.false_positive;
  s.truth_pixels = s.true_positive + s.false_negative;
  const size_t either = s.true_positive + s.false_positive + s.false_negative;
  s.iou = either ? double(s.true_positive) / double(either) : 1.0;
  s.precision = s.mask_pixels ? double(s.true_positive) / double(s.mask_pixels) : 1.0;
  s.recall = s.truth_pixels ? double(s.true_positive) / double(s.truth_pixels) : 1.0;
  return s;
}

}  // namespace hair::eval
