#include "server/hair/connection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/nearest_points.h"
#include "server/hair/spline.h"

namespace hair::strands {

const char* PieceClassificationName(PieceClassification c) {
  switch (c) {
    case PieceClassification::kAuto: return "auto";
    case PieceClassification::kSkull: return "skull";
    case PieceClassification::kHeight: return "height";
    case PieceClassification::kNone: return "none";
  }
  return "?";
}

Status ConnectionOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("connection options: " + m); };
  if (!(height_delta_m >= 0)) return bad("height_delta_m must be >= 0");
  if (!(scalp_distance_m > 0)) return bad("scalp_distance_m must be > 0");
  if (!(alpha_rad >= 0 && beta_m >= 0 && gamma_per_m >= 0) || alpha_rad + beta_m + gamma_per_m <= 0)
    return bad("alpha_rad, beta_m and gamma_per_m must be >= 0 and not all 0");
  if (!(slope_floor_rad > 0 && distance_floor_m > 0 && curvature_floor_per_m > 0))
    return bad("slope_floor_rad, distance_floor_m and curvature_floor_per_m must be > 0");
  if (!(max_gap_m > 0)) return bad("max_gap_m must be > 0");
  if (!(max_angle_deg > 0 && max_angle_deg <= 180)) return bad("max_angle_deg must be in (0, 180]");
  if (!(max_offset_deg > 0 && max_offset_deg <= 180)) return bad("max_offset_deg must be in (0, 180]");
  if (!(min_chord_m >= 0)) return bad("min_chord_m must be >= 0");
  if (!(end_window_m > 0)) return bad("end_window_m must be > 0");
  if (!(fill_step_m >= 0)) return bad("fill_step_m must be >= 0");
  if (max_rounds < 1) return bad("max_rounds must be >= 1");
  return Status::Ok();
}

std::string ConnectionSummary::BriefReport() const {
  char buf[320];
  std::snprintf(buf, sizeof(buf),
                "%zu strands -> %zu (%zu references, %zu pieces, %zu degenerate): %zu connections in %d rounds; %zu pieces "
                "unconnected (%zu out of reach, %zu out of angle); ",
                strands_before, strands_after, references, pieces, degenerate, connections, rounds, pieces_unconnected, rejected_by_distance,
                rejected_by_angle);
  return buf + StageSummary::BriefReport();
}

namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return RadToDeg(std::atan2(a.cross(b).norm(), a.dot(b))); }

struct Segment {
  bool valid = false;
  std::optional<StrandSpline> spline;
  StrandShape shape;
};

struct Edge {
  int from = -1;  // tip of
  double weight = 0, gap_m = 0, angle_deg = 0;
};

// (4.12) with floored denominators.
double Weight(const ConnectionOptions& o, const EndShape& tip, const EndShape& root, double gap_m) {
  double slope_diff_rad, kappa_diff;
  if (o.plane_weight) {
    double a = std::abs(tip.slope_angle_deg - root.slope_angle_deg);  // slope lines: undirected, mod 180
    slope_diff_rad = DegToRad(std::min(a, 180 - a));
    kappa_diff = std::abs(tip.plane_curvature_per_m - root.plane_curvature_per_m);
  } else {
    slope_diff_rad = DegToRad(AngleDeg(tip.outward, -root.outward));
    kappa_diff = std::abs(tip.curvature_per_m - root.curvature_per_m);
  }
  return o.alpha_rad / (slope_diff_rad + o.slope_floor_rad) + o.beta_m / (gap_m + o.distance_floor_m) +
         o.gamma_per_m / (kappa_diff + o.curvature_floor_per_m);
}

// The points that go between a's tip and b's root: D, C, E (4.14)-(4.17), then, with fill_step_m,
// the spline through the ends and those points sampled evenly across the gap.
std::vector<Eigen::Vector3d> GapPoints(const ConnectionOptions& o, const StrandSpline& a, const StrandSpline& b) {
  const Eigen::Vector3d pa = a.points().back(), pb = b.points().front();
  const double gap = (pb - pa).norm();
  if (gap <= 1e-9) return {};
  const Eigen::Vector3d d = (a.Evaluate(a.t_end()) + a.Evaluate(a.t_end() + a.last_step())) / 2;       // (4.14)
  const Eigen::Vector3d e = (b.Evaluate(b.t_begin()) + b.Evaluate(b.t_begin() - b.first_step())) / 2;  // (4.16)
  const Eigen::Vector3d c = (d + e) / 2;                                                               // (4.17)
  // D and E are half a point step beyond each end; across a gap shorter than that they would
  // overshoot each other, so keep only what lies in order between the ends.
  const Eigen::Vector3d u = (pb - pa) / gap;
  const double sd = (d - pa).dot(u), sc = (c - pa).dot(u), se = (e - pa).dot(u);
  std::vector<Eigen::Vector3d> mid;
  if (sd > 0 && sd < sc && sc < se && se < gap)
    mid = {d, c, e};
  else if (sc > 0 && sc < gap)
    mid = {c};
  if (o.fill_step_m <= 0 || gap <= o.fill_step_m || mid.empty()) return mid;
  std::vector<Eigen::Vector3d> local;
  const size_t ka = std::min<size_t>(4, a.size()), kb = std::min<size_t>(4, b.size());
  for (size_t i = a.size() - ka; i < a.size(); ++i) local.push_back(a.points()[i]);
  local.insert(local.end(), mid.begin(), mid.end());
  for (size_t i = 0; i < kb; ++i) local.push_back(b.points()[i]);
  auto spline = StrandSpline::Fit(local);
  if (!spline.ok() || spline->size() != local.size()) return mid;
  const double s0 = spline->ArcLengthAtKnot(ka - 1), s1 = spline->ArcLengthAtKnot(ka + mid.size());
  const int steps = std::max(2, int(std::ceil((s1 - s0) / o.fill_step_m)));
  std::vector<Eigen::Vector3d> fill;
  for (int k = 1; k < steps; ++k) fill.push_back(spline->Evaluate(spline->ParameterAtArcLength(s0 + (s1 - s0) * k / steps)));
  return fill;
}

}  // namespace

Result<ConnectionResult> ConnectPieces(const ConnectionOptions& o, const std::vector<Strand>& input, const std::optional<Sphere>& skull) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  PieceClassification cls = o.classification;
  if (cls == PieceClassification::kAuto) cls = skull ? PieceClassification::kSkull : PieceClassification::kHeight;
  if (cls == PieceClassification::kSkull && (!skull || !(skull->radius_m > 0)))
    return InvalidArgument("connection: classification by skull needs a skull sphere of radius > 0");
  const size_t n = input.size();
  for (size_t i = 0; i < n; ++i)
    for (const auto& p : input[i].points)
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        return InvalidArgument("connection: strand " + std::to_string(i) + " has a non-finite point");

  ConnectionResult result;
  ConnectionSummary& sum = result.summary;
  sum.strands_before = n;
  std::vector<Segment> seg(n);
  for (size_t i = 0; i < n; ++i) {
    auto spline = StrandSpline::Fit(input[i]);
    if (!spline.ok() || spline->Length() <= 0) {
      ++sum.degenerate;
      continue;
    }
    seg[i].valid = true;
    seg[i].shape = DescribeStrand(*spline, o.end_window_m);
    seg[i].spline = std::move(spline).value();
  }

  // Classification.
  result.reference.assign(n, false);
  double boundary_y = 0;  // (4.5)
  if (cls == PieceClassification::kHeight) {
    double sum_y = 0;
    size_t count = 0;
    for (const Segment& s : seg)
      if (s.valid) sum_y += s.shape.root.point.y(), ++count;
    boundary_y = count ? sum_y / double(count) - o.height_delta_m : 0;
  }
  for (size_t i = 0; i < n; ++i) {
    if (!seg[i].valid) continue;
    const Eigen::Vector3d& root = seg[i].shape.root.point;
    if (cls == PieceClassification::kNone)
      result.reference[i] = false;
    else if (cls == PieceClassification::kHeight)
      result.reference[i] = root.y() > boundary_y;  // (4.5)
    else
      result.reference[i] = std::abs((root - skull->centre_m).norm() - skull->radius_m) <= o.scalp_distance_m;
    ++(result.reference[i] ? sum.references : sum.pieces);
  }

  // Candidate pairs: every piece's root against the tips in reach (a kd-tree over the tips).
  std::vector<Eigen::Vector3f> tips;
  std::vector<int> tip_owner;
  for (size_t i = 0; i < n; ++i)
    if (seg[i].valid) tips.push_back(seg[i].shape.tip.point.cast<float>()), tip_owner.push_back(int(i));
  NearestPoints tip_tree(tips);
  std::vector<std::vector<Edge>> edges(n);  // per piece, the tips it may join
  std::vector<uint32_t> found;
  for (size_t j = 0; j < n; ++j) {
    if (!seg[j].valid || result.reference[j]) continue;
    const EndShape& root = seg[j].shape.root;
    tip_tree.WithinRadius(root.point.cast<float>(), float(o.max_gap_m), &found);
    bool in_reach = false;
    for (uint32_t f : found) {
      const int i = tip_owner[f];
      if (i == int(j)) continue;
      const EndShape& tip = seg[i].shape.tip;
      const Eigen::Vector3d chord = root.point - tip.point;
      const double gap = chord.norm();
      if (gap > o.max_gap_m) continue;
      in_reach = true;
      const double angle = AngleDeg(tip.outward, -root.outward);
      if (angle > o.max_angle_deg) continue;
      if (gap >= o.min_chord_m && (AngleDeg(chord, tip.outward) > o.max_offset_deg || AngleDeg(chord, -root.outward) > o.max_offset_deg)) continue;
      edges[j].push_back({i, Weight(o, tip, root, gap), gap, angle});
    }
    sum.candidate_pairs += edges[j].size();
    if (!in_reach)
      ++sum.rejected_by_distance;
    else if (edges[j].empty())
      ++sum.rejected_by_angle;
  }

  // Two-way selection, in rounds.
  // Without classes every tip is a chain's tail from the start; head_of keeps chains from closing into loops.
  std::vector<bool> in_chain(result.reference), tail_free(n, true), piece_free(n, false);
  if (cls == PieceClassification::kNone) in_chain.assign(n, true);
  for (size_t j = 0; j < n; ++j) piece_free[j] = seg[j].valid && !result.reference[j];
  std::vector<int> next(n, -1), prev(n, -1), head_of(n);
  for (size_t i = 0; i < n; ++i) head_of[i] = int(i);
  std::vector<int> best_piece(n, -1);
  std::vector<const Edge*> best_edge(n, nullptr);
  for (int round = 1; round <= o.max_rounds; ++round) {
    std::vector<int> picked_tails;
    for (size_t j = 0; j < n; ++j) {
      if (!piece_free[j]) continue;
      const Edge* pick = nullptr;
      for (const Edge& e : edges[j])
        if (in_chain[e.from] && tail_free[e.from] && head_of[e.from] != int(j) && (!pick || e.weight > pick->weight)) pick = &e;
      if (!pick) continue;
      const int i = pick->from;
      if (best_piece[i] < 0) picked_tails.push_back(i);
      if (best_piece[i] < 0 || pick->weight > best_edge[i]->weight) best_piece[i] = int(j), best_edge[i] = pick;
    }
    if (picked_tails.empty()) break;
    sum.rounds = round;
    for (int i : picked_tails) {
      const int j = best_piece[i];
      const Edge& e = *best_edge[i];
      best_piece[i] = -1;
      best_edge[i] = nullptr;
      if (head_of[i] == j) continue;  // an earlier link of this round made j the start of i's chain
      for (int k = j; k >= 0; k = next[k]) head_of[k] = head_of[i];
      tail_free[i] = false;
      piece_free[j] = false;
      in_chain[j] = true;
      next[i] = j;
      prev[j] = i;
      result.connections.push_back({i, j, e.weight, e.gap_m, e.angle_deg, round});
    }
  }
  sum.connections = result.connections.size();

  // Output: every chain from its first strand, then the strands that joined nothing.
  for (size_t h = 0; h < n; ++h) {
    if (prev[h] >= 0) continue;
    std::vector<int> chain;
    for (int k = int(h); k >= 0; k = next[k]) chain.push_back(k);
    if (!seg[h].valid) {
      result.strands.push_back(input[h]);
      result.sources.push_back(chain);
      continue;
    }
    std::vector<Eigen::Vector3d> points = seg[chain[0]].spline->points();
    for (size_t c = 1; c < chain.size(); ++c) {
      const StrandSpline& a = *seg[chain[c - 1]].spline;
      const StrandSpline& b = *seg[chain[c]].spline;
      for (const auto& p : GapPoints(o, a, b)) points.push_back(p);
      // Ends that touch would give a doubled point.
      const bool touching = (b.points().front() - points.back()).norm() <= 1e-9;
      points.insert(points.end(), b.points().begin() + (touching ? 1 : 0), b.points().end());
    }
    result.strands.push_back(ToStrand(points));
    result.sources.push_back(chain);
    if (!result.reference[h] && seg[h].valid && chain.size() == 1) ++sum.pieces_unconnected;
  }
  sum.strands_after = result.strands.size();
  sum.termination = Termination::kConverged;
  sum.message = "connected " + std::to_string(sum.connections) + " pairs";
  sum.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::strands
