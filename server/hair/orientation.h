// The orientation field of a hair photo (issue 13, stage 4b, our addition to thesis §4.3): a bank of
// oriented Gabor filters gives each pixel the angle of its fine texture and a confidence (Paris et
// al. 2004), and refinement passes re-filter the orientation field itself (after Chai et al. 2012).
#pragma once

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands {

struct OrientationOptions {
  // Orientations in the filter bank, evenly over [0, pi) (16..180).
  int num_orientations = 32;
  // Gabor envelope across the stripes, working-level px (0.5..20). Paris et al. use 1.8 with a
  // wavelength of 4; on the simulated DSLR views at half resolution 1.2 and 2.5 put more traced
  // points within 2.5 px and 10 deg of the truth (wavy 0.54 -> 0.60, curly 0.46 -> 0.50, front view).
  double gabor_sigma_px = 1.2;
  // Gabor envelope along the stripes over the one across, (>= 1): sigma_v / sigma_u (2.4 / 1.8).
  double gabor_elongation = 1.33;
  // Gabor wavelength, working-level px (2..40): about twice the width of one strand there.
  double gabor_wavelength_px = 2.5;
  // Refinement passes that filter the orientation field itself (0..5; the issue asks >= 1): each
  // gives a pixel the orientation its neighbours along the strand agree on, with a line kernel
  // per orientation (see RefineField in the .cc), and quiets lone or crossing angles.
  int refinement_passes = 1;
  // The refinement's line kernel: Gaussian sigma along the line, working-level px (0.5..20); across
  // it is 0.7 px.
  double refine_length_px = 3.0;
  // Line orientations the refinement tries, evenly over [0, pi) (8..180); the best is refined to
  // between bins by a parabola, as the bank's.
  int refine_orientations = 16;
  // The photo is filtered at the level whose width is this many px (16..; at least the photo's
  // width = full resolution). 2376 is half of the 4752 px DSLR, where a strand is ~2-3 px wide.
  int working_width_px = 2376;
  // Only the mask's bounding box grown by this many working-level px is filtered (>= 0); the rest
  // of the field has confidence 0.
  int crop_margin_px = 12;
  // Gaussian on the confidence-weighted doubled-angle vectors of the last pass, working-level px
  // (0 = none, .. 10), after the refinement: smooths the angle isotropically.
  double smoothing_sigma_px = 0.0;
  // Confidence is the response of the best filter less the bank's mean, divided by the larger of
  // its 99th percentile inside the mask and this floor, grey levels (0..255, > 0); so 1 is a
  // strongly oriented hair pixel of this photo and a photo with no texture stays near 0.
  double min_response = 3.0;
  Status Validate() const;
};

struct OrientationSummary : StageSummary {
  int working_width_px = 0, working_height_px = 0;  // the field's size
  PixelBox filtered_box;                            // the part of the field that was filtered, working-level px
  int passes = 0;                                   // filterings done: 1 + refinement_passes
  double response_scale = 0;                        // the divisor of the last pass's confidence, grey levels
  double mean_mask_confidence = 0;                  // mean confidence over the mask's pixels (0..1)
};

struct OrientationResult {
  // At the working level over the whole photo: field pixel (x, y) is full-resolution pixel
  // ((x + 0.5) / scale - 0.5, (y + 0.5) / scale - 0.5). Confidence is in [0, 1].
  OrientationField field;
  // Working level over full resolution, field.width / photo.width (<= 1).
  double scale = 1;
  OrientationSummary summary;
};

// `photo` is 8-bit RGB at full resolution; `mask` is the hair mask at the same size, or empty
// for the whole photo. Errors: bad options, an empty photo, a mask of another size, or a mask
// with no pixel set.
Result<OrientationResult> ComputeOrientationField(const OrientationOptions& options, const ColorImage& photo, const Mask& mask);

}  // namespace hair::strands
