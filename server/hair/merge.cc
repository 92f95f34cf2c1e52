#include "server/hair/merge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>

#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/nearest_points.h"
#include "server/hair/smoothing.h"
#include "server/hair/spline.h"

namespace hair::strands {

const char* DuplicateMergeName(DuplicateMerge m) { return m == DuplicateMerge::kAverage ? "average" : "keep-longer"; }

Status MergeOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("merge options: " + m); };
  if (!(sample_step_m > 0)) return bad("sample_step_m must be > 0");
  if (query_stride < 1) return bad("query_stride must be >= 1");
  if (!(overlap_distance_m > 0)) return bad("overlap_distance_m must be > 0");
  if (!(overlap_angle_deg > 0 && overlap_angle_deg <= 90)) return bad("overlap_angle_deg must be in (0, 90]");
  if (!(min_overlap_share > 0 && min_overlap_share <= 1)) return bad("min_overlap_share must be in (0, 1]");
  return Status::Ok();
}

std::string MergeSummary::BriefReport() const {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "%zu views, %zu strands -> %zu (%zu duplicates absorbed into %zu, %zu dropped); ", views, strands_in, strands_out,
                duplicates_absorbed, strands_seen_twice, dropped);
  return buf + StageSummary::BriefReport();
}

namespace {

std::vector<Eigen::Vector3d> Tangents(const std::vector<Eigen::Vector3d>& p) {
  const size_t n = p.size();
  std::vector<Eigen::Vector3d> t(n, Eigen::Vector3d::UnitY());
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = p[std::min(i + 1, n - 1)] - p[i == 0 ? 0 : i - 1];
    if (d.norm() > 0) t[i] = d.normalized();
  }
  return t;
}

}  // namespace

Result<MergeResult> MergeViews(const MergeOptions& o, const std::vector<std::vector<Strand>>& views) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  MergeResult result;
  MergeSummary& sum = result.summary;
  sum.views = views.size();

  struct Item {
    StrandSource source;
    std::vector<Eigen::Vector3d> points;  // as given
    std::vector<Eigen::Vector3d> tangents;
    double length_m = 0;
    uint32_t first = 0, count = 0;  // its resampled points in the global arrays
    uint32_t queried = 0;           // of which every query_stride-th, from the first, asks for neighbours
  };
  std::vector<Item> items;
  std::vector<Eigen::Vector3f> cloud;
  std::vector<Eigen::Vector3f> cloud_tangent;
  std::vector<int> owner;
  for (size_t v = 0; v < views.size(); ++v)
    for (size_t i = 0; i < views[v].size(); ++i) {
      ++sum.strands_in;
      const Strand& s = views[v][i];
      for (const auto& q : s.points)
        if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
          return InvalidArgument("merge: view " + std::to_string(v) + " strand " + std::to_string(i) + " has a non-finite point");
      Item it;
      it.source = {int(v), int(i)};
      for (const auto& q : s.points) {
        Eigen::Vector3d p(q[0], q[1], q[2]);
        if (it.points.empty() || (p - it.points.back()).norm() > 1e-9) it.points.push_back(p);
      }
      it.length_m = PolylineLength(it.points);
      if (it.points.size() < 2 || it.length_m <= 0) {
        ++sum.dropped;
        continue;
      }
      it.tangents = Tangents(it.points);
      const auto resampled = ResampleByArcLength(it.points, std::max(2, int(std::ceil(it.length_m / o.sample_step_m)) + 1));
      const auto tangents = Tangents(resampled);
      it.first = uint32_t(cloud.size());
      it.count = uint32_t(resampled.size());
      it.queried = (it.count + uint32_t(o.query_stride) - 1) / uint32_t(o.query_stride);
      for (size_t k = 0; k < resampled.size(); ++k) {
        cloud.push_back(resampled[k].cast<float>());
        cloud_tangent.push_back(tangents[k].cast<float>());
        owner.push_back(int(items.size()));
      }
      items.push_back(std::move(it));
    }
  // A kd-tree per view: a query searches the other views' trees only, so its own strand's points
  // and its own view's dense crown never come back.
  std::vector<size_t> view_first(views.size() + 1, cloud.size());
  for (size_t i = items.size(); i-- > 0;) view_first[size_t(items[i].source.view)] = items[i].first;
  for (size_t v = views.size(); v-- > 0;) view_first[v] = std::min(view_first[v], view_first[v + 1]);
  std::vector<std::vector<Eigen::Vector3f>> view_cloud(views.size());
  std::vector<std::unique_ptr<NearestPoints>> view_tree(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    view_cloud[v].assign(cloud.begin() + long(view_first[v]), cloud.begin() + long(view_first[v + 1]));
    view_tree[v] = std::make_unique<NearestPoints>(view_cloud[v]);
  }
  // The points of view v's strands within radius_m of q (global indices).
  auto near_in_view = [&](size_t v, const Eigen::Vector3f& q, float radius_m, std::vector<uint32_t>* out) {
    view_tree[v]->WithinRadius(q, radius_m, out);
    for (uint32_t& l : *out) l += uint32_t(view_first[v]);
  };
  const float radius = float(o.overlap_distance_m);
  const float min_cos = float(std::cos(DegToRad(o.overlap_angle_deg)));

  // One pass over every resampled point: for each strand a, how many of its points lie near each
  // other strand c (within the distance, tangents within the angle), as (c, a, count) rows.
  struct Near {
    uint32_t target, source, count;
  };
  std::vector<Near> near;
  {
    std::vector<uint64_t> pairs;  // target << 32 | source, one per source point and target strand
    std::vector<int> stamp(items.size(), -1);
    std::vector<uint32_t> found;
    for (uint32_t k = 0; k < cloud.size(); ++k) {
      const int a = owner[k];
      if ((k - items[size_t(a)].first) % uint32_t(o.query_stride) != 0) continue;
      const size_t own_view = size_t(items[size_t(a)].source.view);
      for (size_t v = 0; v < views.size(); ++v) {
        if (v == own_view && !o.within_view) continue;
        near_in_view(v, cloud[k], radius, &found);
        for (uint32_t f : found) {
          const int c = owner[f];
          if (c == a || stamp[size_t(c)] == int(k)) continue;
          if (std::abs(cloud_tangent[f].dot(cloud_tangent[k])) < min_cos) continue;
          stamp[size_t(c)] = int(k);
          pairs.push_back(uint64_t(c) << 32 | uint32_t(a));
        }
      }
    }
    std::sort(pairs.begin(), pairs.end());
    for (size_t i = 0; i < pairs.size();) {
      size_t j = i;
      while (j < pairs.size() && pairs[j] == pairs[i]) ++j;
      near.push_back({uint32_t(pairs[i] >> 32), uint32_t(pairs[i] & 0xffffffffu), uint32_t(j - i)});
      i = j;
    }
  }
  std::vector<size_t> near_begin(items.size() + 1, 0);  // rows of target t: [near_begin[t], near_begin[t + 1])
  for (const Near& n : near) ++near_begin[n.target + 1];
  for (size_t t = 0; t < items.size(); ++t) near_begin[t + 1] += near_begin[t];

  std::vector<size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return items[a].length_m > items[b].length_m; });
  std::vector<bool> absorbed(items.size(), false), done(items.size(), false);
  std::vector<uint32_t> found;
  struct Output {
    size_t item;
    std::vector<Eigen::Vector3d> points;
    std::vector<StrandSource> sources;
  };
  std::vector<Output> outputs;
  for (size_t s : order) {
    if (absorbed[s]) continue;
    done[s] = true;
    const Item& is = items[s];
    // Its duplicates: strands not yet taken (so no longer than it) with enough of their points near it.
    std::vector<size_t> candidates;
    for (size_t r = near_begin[s]; r < near_begin[s + 1]; ++r) {
      const size_t c = near[r].source;
      if (!absorbed[c] && !done[c] && double(near[r].count) >= o.min_overlap_share * double(items[c].queried)) candidates.push_back(c);
    }
    Output out{s, is.points, {is.source}};
    std::vector<Eigen::Vector3d> acc = is.points;
    std::vector<int> acc_n(is.points.size(), 1);
    for (size_t c : candidates) {
      const Item& ic = items[c];
      absorbed[c] = true;
      ++sum.duplicates_absorbed;
      out.sources.push_back(ic.source);
      if (o.duplicates != DuplicateMerge::kAverage) continue;
      for (size_t k = 0; k < is.points.size(); ++k) {
        near_in_view(size_t(ic.source.view), is.points[k].cast<float>(), radius, &found);
        float best = radius * radius;
        int best_f = -1;
        for (uint32_t f : found) {
          if (size_t(owner[f]) != c || std::abs(cloud_tangent[f].dot(is.tangents[k].cast<float>())) < min_cos) continue;
          const float d2 = (cloud[f] - is.points[k].cast<float>()).squaredNorm();
          if (d2 <= best) best = d2, best_f = int(f);
        }
        if (best_f >= 0) acc[k] += cloud[size_t(best_f)].cast<double>(), ++acc_n[k];
      }
    }
    if (out.sources.size() > 1) {
      ++sum.strands_seen_twice;
      if (o.duplicates == DuplicateMerge::kAverage)
        for (size_t k = 0; k < acc.size(); ++k) out.points[k] = acc[k] / double(acc_n[k]);
    }
    outputs.push_back(std::move(out));
  }
  std::sort(outputs.begin(), outputs.end(), [](const Output& a, const Output& b) { return a.item < b.item; });
  for (Output& out : outputs) {
    result.strands.push_back(ToStrand(out.points));
    result.sources.push_back(std::move(out.sources));
  }
  sum.strands_out = result.strands.size();
  sum.termination = Termination::kConverged;
  sum.message = "merged " + std::to_string(sum.strands_in) + " strands of " + std::to_string(sum.views) + " views";
  sum.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::strands
