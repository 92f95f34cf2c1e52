// The thesis's 2D hair segmentation (§4.1.2-4.1.3), kept for comparison with the default
// (segmentation.h): threshold, Sobel, dilation, flood fill (repeated if needed), contour, mask,
// inside the operator's crop box.
#pragma once

#include "common/core/status.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands {

// The thesis's method (§4.1.2-4.1.3) inside a crop box (the operator's rectangle in the thesis).
struct ThesisSegmentationOptions {
  // The photo is shrunk (area interpolation) so that the crop box is at most this wide, px (>= 32).
  int work_width_px = 1000;
  // Grey level below which a pixel is hair in the binary image (hair is darker than skin and
  // backdrop), 0..255; -1 = Otsu's threshold over the crop box.
  int threshold = -1;
  // Side of the square dilation that closes the first Sobel contour, working px (odd, >= 1);
  // each repetition grows it by dilation_step_px.
  int dilation_px = 3;
  int dilation_step_px = 2;
  // Sobel, dilation and flood fill are repeated until the largest closed area holds at least this
  // share of the crop box (0..1), at most max_repetitions times (>= 1).
  double min_closed_fraction = 0.05;
  int max_repetitions = 4;
  Status Validate() const;
};

// Errors: an empty photo, or a crop box that does not overlap it (an empty box means the whole
// photo). No closed area is a result with termination kFailed and an empty mask.
Result<SegmentationResult> SegmentHairThesis(const ThesisSegmentationOptions& options, const ColorImage& photo, const PixelBox& crop);

}  // namespace hair::strands
