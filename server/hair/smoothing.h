// Strand smoothing and resampling (thesis §4.3.3.3, (4.18), §5.1): samples along each strand's
// centripetal spline, a median filter, a moving average, then control points evenly spaced by arc
// length for the particle system.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"

namespace hair::strands {

struct SmoothingOptions {
  // Points sampled along each strand's spline, evenly by arc length, before filtering (>= 3).
  int samples = 30;
  // A longer strand takes more samples, so that they lie at most this far apart, metres (0 = always
  // `samples`; else 0.0005..0.05): the filter windows then span a length, not a share of the strand,
  // and a long curly strand keeps its curls (the thesis's 30 samples put the median's 9 points
  // over 35 mm of a 110 mm strand, a whole curl period).
  double max_sample_spacing_m = 0.0015;
  // Median filter window, points (odd, >= 1): the thesis's point and its eight neighbours.
  int median_window = 9;
  // Moving average window (4.18), points (odd, >= 1).
  int average_window = 5;
  // Control points per output strand, evenly by arc length, root and tip included (>= 2).
  int control_points = 25;
  Status Validate() const;
};

struct SmoothingSummary : StageSummary {
  size_t strands_in = 0, strands_out = 0;
  size_t dropped = 0;  // fewer than 2 distinct points or zero length
  // Mean over strands of the RMS distance from each smoothed sample to the spline sample it came
  // from: how much the filters moved the strands, metres.
  double mean_rms_shift_m = 0;
  std::string BriefReport() const;
};

struct SmoothingResult {
  std::vector<Strand> strands;
  std::vector<int> source;  // per output strand, its input index
  SmoothingSummary summary;
};

// Per coordinate, a median over a window centred on each point. Where the window would run past
// an end it shrinks symmetrically, so the end points stay where they are (the thesis does not say;
// the root must stay on the scalp).
std::vector<Eigen::Vector3d> MedianFilter(const std::vector<Eigen::Vector3d>& points, int window);
// (4.18) with the window centred (y_i = mean of x_{i-h..i+h}) rather than leading (x_{i..i+M-1}),
// which would move the strand (M - 1) / 2 points toward its tip and drop M - 1 points; ends shrink
// as in MedianFilter.
std::vector<Eigen::Vector3d> MovingAverage(const std::vector<Eigen::Vector3d>& points, int window);
// `count` (>= 2) points evenly spaced by arc length along the polyline, both ends included. The
// thesis's C(n/m) ... C(n) of (5.1) leaves out C(0), the root; we keep it. Fewer than 2 points in:
// returned as they are.
std::vector<Eigen::Vector3d> ResampleByArcLength(const std::vector<Eigen::Vector3d>& polyline, int count);

// Errors: invalid options or a non-finite point. Degenerate strands are dropped and counted.
Result<SmoothingResult> SmoothStrands(const SmoothingOptions& options, const std::vector<Strand>& strands);

}  // namespace hair::strands
