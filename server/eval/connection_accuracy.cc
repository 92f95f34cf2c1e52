#include "server/eval/connection_accuracy.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <unordered_map>

#include "common/core/stopwatch.h"
#include "common/geometry/nearest_points.h"
#include "server/eval/strand_metrics.h"

namespace hair::eval {

Status ConnectionAccuracyOptions::Validate() const {
  if (!(assign_distance_m > 0)) return InvalidArgument("connection accuracy: assign_distance_m must be > 0");
  if (!(min_assigned_share > 0 && min_assigned_share <= 1)) return InvalidArgument("connection accuracy: min_assigned_share must be in (0, 1]");
  if (!(resample_step_m > 0)) return InvalidArgument("connection accuracy: resample_step_m must be > 0");
  return Status::Ok();
}

std::string ConnectionAccuracySummary::BriefReport() const {
  char buf[300];
  std::snprintf(buf, sizeof(buf), "%zu/%zu pieces assigned; %zu connections made, %zu right (%.3f); %zu should, %zu missed (%.3f)", pieces_assigned,
                pieces, made, right, right_share, should, missed, missed_share);
  std::string s = buf;
  if (!converged()) s += "; " + StageSummary::BriefReport();
  return s;
}

Result<ConnectionAccuracySummary> MeasureConnectionAccuracy(const ConnectionAccuracyOptions& o, const std::vector<Strand>& pieces,
                                                            const std::vector<std::pair<int, int>>& connections, const std::vector<Strand>& truth) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (truth.empty()) return InvalidArgument("connection accuracy: no true strands");
  for (const auto& [a, b] : connections)
    if (a < 0 || b < 0 || size_t(a) >= pieces.size() || size_t(b) >= pieces.size())
      return InvalidArgument("connection accuracy: connection (" + std::to_string(a) + ", " + std::to_string(b) + ") is outside the " +
                             std::to_string(pieces.size()) + " pieces");
  ConnectionAccuracySummary sum;
  sum.pieces = pieces.size();
  sum.truth_strands = truth.size();
  std::vector<Eigen::Vector3f> points;
  std::vector<int> owner;
  std::vector<float> arc;
  for (size_t t = 0; t < truth.size(); ++t) {
    const Strand r = ResampleStrand(truth[t], o.resample_step_m);
    float s = 0;
    for (size_t k = 0; k < r.points.size(); ++k) {
      Eigen::Vector3f p(r.points[k][0], r.points[k][1], r.points[k][2]);
      if (k > 0) s += (p - points.back()).norm();
      points.push_back(p);
      owner.push_back(int(t));
      arc.push_back(s);
    }
  }
  NearestPoints tree(points);
  const float max_d2 = float(o.assign_distance_m * o.assign_distance_m);
  sum.assignment.assign(pieces.size(), -1);
  std::vector<float> position(pieces.size(), 0);
  std::vector<size_t> first(truth.size() + 1, points.size());  // truth t's points: [first[t], first[t + 1])
  for (size_t k = points.size(); k-- > 0;) first[size_t(owner[k])] = k;
  for (size_t t = truth.size(); t-- > 0;) first[t] = std::min(first[t], first[t + 1]);
  std::vector<uint32_t> knn;
  for (size_t i = 0; i < pieces.size(); ++i) {
    // Candidates: the strands of the few true points nearest any of the piece's points.
    std::vector<int> candidates;
    for (const auto& q : pieces[i].points) {
      const Eigen::Vector3f p(q[0], q[1], q[2]);
      tree.KNearest(p, 8, &knn);
      for (uint32_t k : knn)
        if ((points[k] - p).squaredNorm() <= max_d2) candidates.push_back(owner[k]);
    }
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    // The one nearest on average over all the piece's points.
    int best = -1;
    double best_mean = 0;
    std::vector<float> best_arcs;
    for (int t : candidates) {
      double sum_d = 0;
      size_t within = 0;
      std::vector<float> arcs;
      for (const auto& q : pieces[i].points) {
        const Eigen::Vector3f p(q[0], q[1], q[2]);
        float d2 = std::numeric_limits<float>::max();
        size_t at = first[size_t(t)];
        for (size_t k = first[size_t(t)]; k < first[size_t(t) + 1]; ++k)
          if (const float e = (points[k] - p).squaredNorm(); e < d2) d2 = e, at = k;
        sum_d += std::sqrt(double(d2));
        if (d2 <= max_d2) ++within, arcs.push_back(arc[at]);
      }
      const double mean = sum_d / double(pieces[i].points.size());
      if (double(within) < o.min_assigned_share * double(pieces[i].points.size())) continue;
      if (best < 0 || mean < best_mean) best = t, best_mean = mean, best_arcs = std::move(arcs);
    }
    if (best < 0) continue;
    std::nth_element(best_arcs.begin(), best_arcs.begin() + long(best_arcs.size() / 2), best_arcs.end());
    sum.assignment[i] = best;
    position[i] = best_arcs[best_arcs.size() / 2];
    ++sum.pieces_assigned;
  }
  std::set<std::pair<int, int>> joined;
  for (const auto& [a, b] : connections) {
    ++sum.made;
    if (sum.assignment[a] >= 0 && sum.assignment[a] == sum.assignment[b]) ++sum.right;
    joined.insert({std::min(a, b), std::max(a, b)});
  }
  std::unordered_map<int, std::vector<int>> by_truth;
  for (size_t i = 0; i < pieces.size(); ++i)
    if (sum.assignment[i] >= 0) by_truth[sum.assignment[i]].push_back(int(i));
  for (auto& [t, list] : by_truth) {
    std::sort(list.begin(), list.end(), [&](int a, int b) { return position[a] < position[b]; });
    for (size_t k = 1; k < list.size(); ++k) {
      ++sum.should;
      if (!joined.count({std::min(list[k - 1], list[k]), std::max(list[k - 1], list[k])})) ++sum.missed;
    }
  }
  sum.right_share = sum.made ? double(sum.right) / double(sum.made) : 0;
  sum.missed_share = sum.should ? double(sum.missed) / double(sum.should) : 0;
  sum.termination = Termination::kConverged;
  sum.message = "measured";
  sum.time_s = watch.ElapsedS();
  return sum;
}

}  // namespace hair::eval
