// The true strands as far as the cameras see them: each strand's runs of visible points, for
// scoring a reconstruction against what it could have seen (DESIGN §7) and for annotating.
#pragma once

#include <cstdint>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"
#include "common/io/strand_visibility.h"

namespace hair::eval {

// Points [first, first + count) of one true strand.
struct PointRun {
  int strand = 0;
  int first = 0;
  int count = 0;
};

// The runs of visible points of strand `strand` with at least min_points points. Hidden gaps of
// up to max_gap_points points between two visible points are taken into the run (0: none).
std::vector<PointRun> VisibleRuns(const std::vector<uint8_t>& visible, int strand, int min_points, int max_gap_points = 0);

struct VisibleTruth {
  std::vector<Strand> strands;  // one per run, root to tip
  std::vector<PointRun> runs;   // where each came from
  size_t truth_points = 0;      // points of all true strands
  size_t visible_points = 0;    // points visible from at least one station
  size_t dropped_points = 0;    // of those, lone visible points (a run of 1 has no direction)
};

// Per true strand the union over stations of its visible points; its runs of at least 2 points
// become strands. Errors when a station's visibility does not list as many strands, or as many
// points per strand, as `truth`.
Result<VisibleTruth> VisibleTruthStrands(const std::vector<Strand>& truth, const StrandVisibility& visibility);

}  // namespace hair::eval
