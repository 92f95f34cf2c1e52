// Does a photo of hair look like hair (issue 12, item 5): orientation coherence, luminance spread
// and fine contrast of the hair pixels, the statistics real hair photos are compared on.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::eval {

// The method of issue 12; the defaults reproduce the statistics of the Figaro1k photos in
// ../shared/data/photos (its README).
struct RealismOptions {
  // Image and mask are resized (area interpolation) by the one factor that makes the width of the
  // mask's bounding box this many pixels, px (>= 16).
  int mask_width_px = 400;
  // The resized mask is eroded by a square of this side, px (odd, >= 1).
  int erode_px = 9;
  // Gaussian on the grey image before its Sobel (3x3) gradients, px (> 0).
  double gradient_sigma_px = 1.0;
  // Gaussian on the structure tensor (Jxx, Jxy, Jyy), px (> 0).
  double tensor_sigma_px = 3.0;
  // Pixels whose tensor trace is below this fraction of the image's largest trace have no
  // orientation and are left out of the coherence figures (0..1).
  double min_trace_fraction = 1e-3;
  // A pixel with coherence above this counts toward coherent_share (0..1).
  double coherent_above = 0.5;
  // Percentiles of L* whose difference, over the median, is the luminance spread (0 <= low < high <= 100).
  double spread_low_percentile = 5;
  double spread_high_percentile = 95;
  // Gaussian whose blur of L* is subtracted for the fine contrast, px (> 0).
  double fine_sigma_px = 4.0;
  Status Validate() const;
};

// Over the eroded hair mask at the measuring scale. L* is CIE L* on 0..100, from OpenCV's 8-bit
// Lab conversion (L scaled back from 0..255); every figure but median_lightness is a ratio.
struct RealismStats {
  double median_coherence = 0;  // (l1 - l2) / (l1 + l2) of the structure tensor, median
  double coherent_share = 0;    // share of the coherence pixels above coherent_above
  double luminance_spread = 0;  // (p95 - p5) / p50 of L*
  double fine_contrast = 0;     // std(L* - blur(L*)) / p50 of L*
  double median_lightness = 0;  // p50 of L*, 0..100
  int pixels = 0;               // mask pixels measured, after resizing and erosion
  int coherence_pixels = 0;     // of those, the ones whose tensor trace passes min_trace_fraction
  double scale = 0;             // the resize factor applied to the input
};

// `image` is 8-bit RGB; `mask` is image.width x image.height bytes, row-major, non-zero = hair.
// Errors: a mask of the wrong size, no hair in it, nothing left after erosion, or hair whose
// median L* is 0 (the ratios are undefined).
Result<RealismStats> MeasureHairRealism(const RealismOptions& options, const ColorImage& image, std::span<const uint8_t> mask);

// The median of each statistic over several photos (a session's stations); pixels are summed.
RealismStats MedianRealism(const std::vector<RealismStats>& stats);

// Issue 12's targets for simulated hair photos.
struct RealismTargets {
  // Straight and wavy hair: at least this median coherence (0..1).
  double straight_min_median_coherence = 0.7;
  // Straight and wavy hair: at least this share of pixels above coherent_above (0..1).
  double straight_min_coherent_share = 0.75;
  // Curly hair: median coherence in [min, max] (real curls are less coherent) (0..1).
  double curly_min_median_coherence = 0.45;
  double curly_max_median_coherence = 0.7;
  // Curly hair: at least this share of pixels above coherent_above (0..1).
  double curly_min_coherent_share = 0.45;
  // Every style: at least this luminance spread (>= 0).
  double min_luminance_spread = 1.0;
  // Every style: at least this fine contrast (>= 0).
  double min_fine_contrast = 0.12;
  Status Validate() const;
};

struct RealismTargetCheck {
  std::string statistic;    // "median_coherence", "coherent_share", "luminance_spread", "fine_contrast"
  std::string requirement;  // ">= 0.70", "in [0.45, 0.70]"
  double value = 0;
  bool pass = false;
};

// Every target of `style` ("straight", "wavy" or "curly"), each with whether `stats` meets it.
Result<std::vector<RealismTargetCheck>> CheckRealismTargets(const RealismTargets& targets, std::string_view style, const RealismStats& stats);

}  // namespace hair::eval
