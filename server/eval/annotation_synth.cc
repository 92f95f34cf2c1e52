#include "server/eval/annotation_synth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "common/core/stopwatch.h"
#include "server/calib/dslr_map.h"
#include "server/eval/visible_strands.h"

namespace hair::eval {

Status AnnotationSynthOptions::Validate() const {
  if (per_view < 1 || per_view > 10000) return InvalidArgument("annotation synthesis: per_view must be in 1..10000");
  if (!(noise_px >= 0)) return InvalidArgument("annotation synthesis: noise_px must be >= 0");
  if (!(spacing_px > 0)) return InvalidArgument("annotation synthesis: spacing_px must be > 0");
  if (!(min_length_px >= 0)) return InvalidArgument("annotation synthesis: min_length_px must be >= 0");
  if (bridge_gap_points < 0 || bridge_gap_points > 20) return InvalidArgument("annotation synthesis: bridge_gap_points must be in 0..20");
  if (!(spread_fraction >= 0 && spread_fraction <= 2)) return InvalidArgument("annotation synthesis: spread_fraction must be in [0, 2]");
  return Status::Ok();
}

std::string AnnotationSynthSummary::BriefReport() const {
  std::string s;
  for (const auto& v : views) {
    char line[200];
    std::snprintf(line, sizeof line, "station %d: %d strands annotated of %d candidates (%d clumps), median %.0f px long, %.0f px apart\n", v.station,
                  v.annotated, v.candidates, v.clumps, v.median_length_px, v.separation_px);
    s += line;
  }
  return s + StageSummary::BriefReport();
}

namespace {

// A visible run whose projection lies in the photo.
struct Candidate {
  int strand = 0;
  int first = 0;
  int last = 0;
  std::vector<Eigen::Vector2d> pixels;
  double length_px = 0;
  Eigen::Vector2d middle = Eigen::Vector2d::Zero();  // the point halfway along
  double priority = 0;
};

double PolylineLength(const std::vector<Eigen::Vector2d>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// The point at arc length `at` along the polyline (clamped to its ends).
Eigen::Vector2d AtLength(const std::vector<Eigen::Vector2d>& p, double at) {
  for (size_t i = 1; i < p.size(); ++i) {
    const double seg = (p[i] - p[i - 1]).norm();
    if (at <= seg && seg > 0) return p[i - 1] + (p[i] - p[i - 1]) * (at / seg);
    at -= seg;
  }
  return p.back();
}

// Splits a run where its points leave the photo (or fall behind the camera) and keeps the pieces
// at least min_length_px long.
void AddCandidates(const StationCalibration& st, const RigidTransform& station_from_rig, const Strand& strand, const PointRun& run,
                   double min_length_px, std::vector<Candidate>* out) {
  const double w = st.dslr.width - 0.5, h = st.dslr.height - 0.5;
  Candidate c;
  auto flush = [&] {
    if (c.pixels.size() >= 2) {
      c.length_px = PolylineLength(c.pixels);
      if (c.length_px >= min_length_px && c.length_px > 0) {
        c.middle = AtLength(c.pixels, 0.5 * c.length_px);
        out->push_back(c);
      }
    }
    c.pixels.clear();
  };
  for (int k = run.first; k < run.first + run.count; ++k) {
    const auto& q = strand.points[size_t(k)];
    const auto px = calib::ProjectToDslr(st, station_from_rig * Eigen::Vector3d(q[0], q[1], q[2]));
    if (!px || px->x() < -0.5 || px->y() < -0.5 || px->x() > w || px->y() > h) {
      flush();
      continue;
    }
    if (c.pixels.empty()) {
      c.strand = run.strand;
      c.first = k;
    }
    c.last = k;
    c.pixels.push_back(*px);
  }
  flush();
}

// The control points an operator clicks: every spacing_px along the strand from root to tip and
// the tip, without a last step much shorter than the others.
std::vector<Eigen::Vector2d> ControlPoints(const std::vector<Eigen::Vector2d>& pixels, double length_px, double spacing_px) {
  std::vector<Eigen::Vector2d> out;
  for (double at = 0; at < length_px; at += spacing_px) out.push_back(AtLength(pixels, at));
  if (out.size() >= 2 && length_px - (double(out.size()) - 1) * spacing_px < 0.3 * spacing_px) out.pop_back();
  out.push_back(pixels.back());
  return out;
}

// Area the candidates cover in the photo: their points' 32 px grid cells, px².
double CoveredArea(const std::vector<Candidate>& cands) {
  constexpr double kCell = 32;
  std::set<std::pair<int, int>> cells;
  for (const auto& c : cands)
    for (const auto& p : c.pixels) cells.insert({int(std::floor(p.x() / kCell)), int(std::floor(p.y() / kCell))});
  return double(cells.size()) * kCell * kCell;
}

}  // namespace

Result<AnnotationSynthResult> SynthesizeAnnotations(const AnnotationSynthOptions& o, const RigCalibration& rig, const std::vector<Strand>& truth,
                                                    const StrandVisibility& visibility, const std::vector<int>& clump, const std::string& session) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  if (!clump.empty() && clump.size() != truth.size())
    return InvalidArgument("annotation synthesis: " + std::to_string(clump.size()) + " clump ids, expected one per true strand (" +
                           std::to_string(truth.size()) + ")");
  AnnotationSynthResult r;
  r.annotations.session = session;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0, 1);
  std::string short_views;
  for (const auto& [station, strands] : visibility) {
    const StationCalibration* st = rig.Station(station);
    if (!st)
      return InvalidArgument("annotation synthesis: the visibility names station " + std::to_string(station) +
                             ", the calibration has no such station");
    if (strands.size() != truth.size())
      return InvalidArgument("annotation synthesis: station " + std::to_string(station) + "'s visibility lists " + std::to_string(strands.size()) +
                             " strands, expected the truth's " + std::to_string(truth.size()));
    const RigidTransform station_from_rig = st->rig_from_station.Inverse();
    std::vector<Candidate> cands;
    for (size_t s = 0; s < truth.size(); ++s) {
      if (strands[s].size() != truth[s].points.size())
        return InvalidArgument("annotation synthesis: station " + std::to_string(station) + ", strand " + std::to_string(s) + ": " +
                               std::to_string(strands[s].size()) + " visibility flags, expected " + std::to_string(truth[s].points.size()));
      for (const PointRun& run : VisibleRuns(strands[s], int(s), 2, o.bridge_gap_points))
        AddCandidates(*st, station_from_rig, truth[s], run, o.min_length_px, &cands);
    }
    // An operator prefers long strands but does not rank them exactly: length times a log-normal jitter.
    std::normal_distribution<double> jitter(0, 0.3);
    for (auto& c : cands) c.priority = c.length_px * std::exp(jitter(rng));
    std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) { return a.priority > b.priority; });

    AnnotationViewSummary vs;
    vs.station = station;
    vs.candidates = int(cands.size());
    std::vector<const Candidate*> picks;
    std::set<int> used_clumps;
    double separation = o.spread_fraction * std::sqrt(CoveredArea(cands) / o.per_view);
    while (int(picks.size()) < o.per_view) {
      for (const Candidate& c : cands) {
        if (int(picks.size()) >= o.per_view) break;
        const int cl = clump.empty() ? c.strand : clump[size_t(c.strand)];
        if (used_clumps.count(cl)) continue;
        bool far = true;
        for (const Candidate* p : picks)
          if ((p->middle - c.middle).norm() < separation) {
            far = false;
            break;
          }
        if (!far) continue;
        picks.push_back(&c);
        used_clumps.insert(cl);
      }
      if (int(picks.size()) >= o.per_view || separation < 1) break;
      separation *= 0.7;
    }
    vs.separation_px = separation;
    vs.annotated = int(picks.size());
    vs.clumps = int(used_clumps.size());

    AnnotationView view;
    view.station = station;
    view.image = "station-" + std::to_string(station) + "/dslr.jpg";
    view.width = st->dslr.width;
    view.height = st->dslr.height;
    std::vector<double> lengths;
    for (const Candidate* c : picks) {
      AnnotatedStrand a;
      a.id = int(view.strands.size());
      for (const Eigen::Vector2d& p : ControlPoints(c->pixels, c->length_px, o.spacing_px)) {
        const double x = std::clamp(p.x() + o.noise_px * noise(rng), -0.5, view.width - 0.5);
        const double y = std::clamp(p.y() + o.noise_px * noise(rng), -0.5, view.height - 0.5);
        a.points_px.push_back({x, y});
      }
      r.sources.push_back({station, a.id, c->strand, c->first, c->last});
      lengths.push_back(c->length_px);
      view.strands.push_back(std::move(a));
    }
    if (!lengths.empty()) {
      std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
      vs.median_length_px = lengths[lengths.size() / 2];
    }
    if (vs.annotated < o.per_view) short_views += (short_views.empty() ? "" : ", ") + std::string("station ") + std::to_string(station);
    r.annotations.views.push_back(std::move(view));
    r.summary.views.push_back(vs);
  }
  if (r.annotations.views.empty()) return InvalidArgument("annotation synthesis: the visibility lists no station");
  HAIR_RETURN_IF_ERROR(ValidateStrandAnnotations(r.annotations));
  r.summary.termination = short_views.empty() ? Termination::kConverged : Termination::kNoConvergence;
  r.summary.message = short_views.empty() ? "every view has " + std::to_string(o.per_view) + " strands"
                                          : "too few long visible runs for " + std::to_string(o.per_view) + " strands in " + short_views;
  r.summary.time_s = watch.ElapsedS();
  return r;
}

}  // namespace hair::eval
