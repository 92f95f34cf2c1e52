#include "server/eval/visible_strands.h"

#include <string>

namespace hair::eval {

std::vector<PointRun> VisibleRuns(const std::vector<uint8_t>& visible, int strand, int min_points, int max_gap_points) {
  std::vector<PointRun> runs;
  const int n = int(visible.size());
  int i = 0;
  while (i < n) {
    if (!visible[size_t(i)]) {
      ++i;
      continue;
    }
    const int first = i;
    int last = i;  // last visible point of the run
    for (int k = i + 1; k < n; ++k) {
      if (visible[size_t(k)]) {
        if (k - last - 1 > max_gap_points) break;
        last = k;
      }
    }
    if (last - first + 1 >= min_points) runs.push_back({strand, first, last - first + 1});
    i = last + 1;
  }
  return runs;
}

Result<VisibleTruth> VisibleTruthStrands(const std::vector<Strand>& truth, const StrandVisibility& visibility) {
  std::vector<std::vector<uint8_t>> any(truth.size());
  for (size_t s = 0; s < truth.size(); ++s) any[s].assign(truth[s].points.size(), 0);
  for (const auto& [station, strands] : visibility) {
    const std::string where = "visibility of station " + std::to_string(station);
    if (strands.size() != truth.size())
      return InvalidArgument(where + ": " + std::to_string(strands.size()) + " strands, expected the truth's " + std::to_string(truth.size()));
    for (size_t s = 0; s < truth.size(); ++s) {
      if (strands[s].size() != truth[s].points.size())
        return InvalidArgument(where + ", strand " + std::to_string(s) + ": " + std::to_string(strands[s].size()) + " points, expected the truth's " +
                               std::to_string(truth[s].points.size()));
      for (size_t k = 0; k < strands[s].size(); ++k) any[s][k] |= strands[s][k];
    }
  }
  VisibleTruth out;
  for (size_t s = 0; s < truth.size(); ++s) {
    out.truth_points += truth[s].points.size();
    for (uint8_t v : any[s]) out.visible_points += v;
    for (const PointRun& r : VisibleRuns(any[s], int(s), 1)) {
      if (r.count < 2) {
        ++out.dropped_points;
        continue;
      }
      Strand run;
      run.points.assign(truth[s].points.begin() + r.first, truth[s].points.begin() + r.first + r.count);
      out.strands.push_back(std::move(run));
      out.runs.push_back(r);
    }
  }
  return out;
}

}  // namespace hair::eval
