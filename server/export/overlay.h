// Pictures a person judges a view's hair stages by (issue 13): the hair mask tinted on the DSLR
// photo with its outline, and the 2D strands drawn on it, each in its own colour.
#pragma once

#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair {

// The photo (shrunk to max_width_px when it is wider; 0 = full size) with the mask's pixels
// tinted magenta and the mask's outline drawn in yellow. Error: a mask not of the photo's size.
Result<ColorImage> DrawMaskOverlay(const ColorImage& photo, const strands::Mask& mask, int max_width_px = 0);

// The photo (shrunk likewise) darkened a little, each strand a polyline in its own colour and its
// root (the first point) a white-ringed dot. Points are photo pixels.
Result<ColorImage> DrawStrandsOverlay(const ColorImage& photo, const std::vector<strands::Strand2d>& strands, int max_width_px = 0);

}  // namespace hair
