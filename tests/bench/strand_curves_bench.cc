// Connection analysis, smoothing and the multi-view merge on synthetic occlusions that really
// split strands: true strands (a simulator truth's strands.hair, rig frame) with random gaps cut
// out of some of them, noise on every point, shuffled. Prints the connection accuracy at the
// defaults and as the gates move, and each stage's time; the baseline beside our selection is the
// thesis's own setting (classification by (4.5), no angle gates, gap gate wide open).
//   strand_curves_bench --truth DIR/truth/<name>/strands.hair [--strands 3500] [--seed 1]
#include <CLI/CLI.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include "common/core/stopwatch.h"
#include "common/io/hair_format.h"
#include "server/eval/connection_accuracy.h"
#include "server/hair/connection.h"
#include "server/hair/merge.h"
#include "server/hair/smoothing.h"
#include "server/hair/spline.h"

using hair::Strand;
namespace hs = hair::strands;

namespace {

struct Occluded {
  std::vector<Strand> truth;                     // the chosen true strands
  std::vector<Strand> pieces;                    // shuffled, noisy
  std::vector<std::pair<int, int>> truth_pairs;  // consecutive pieces of one true strand (indices into pieces)
  size_t cut_strands = 0, gaps = 0;
};

Occluded MakeOcclusions(const std::vector<Strand>& all, size_t count, double cut_share, int max_gaps, double gap_min_m, double gap_max_m,
                        double noise_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<size_t> idx(all.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(std::min(count, idx.size()));
  Occluded o;
  std::uniform_real_distribution<double> u01(0, 1);
  std::normal_distribution<double> noise(0, noise_m);
  for (size_t i : idx) {
    const auto p = hs::ToPoints(all[i]);
    if (p.size() < 4) continue;
    o.truth.push_back(all[i]);
    std::vector<double> s(p.size(), 0);
    for (size_t k = 1; k < p.size(); ++k) s[k] = s[k - 1] + (p[k] - p[k - 1]).norm();
    std::vector<bool> keep(p.size(), true);
    if (u01(rng) < cut_share) {
      const int gaps = 1 + int(u01(rng) * max_gaps) % max_gaps;
      ++o.cut_strands;
      for (int g = 0; g < gaps; ++g) {
        const double len = gap_min_m + u01(rng) * (gap_max_m - gap_min_m);
        // The gap lies inside the strand, at least 10 mm from either end.
        if (s.back() < len + 0.02) continue;
        const double start = 0.01 + u01(rng) * (s.back() - len - 0.02);
        for (size_t k = 0; k < p.size(); ++k)
          if (s[k] >= start && s[k] <= start + len) keep[k] = false;
        ++o.gaps;
      }
    }
    std::vector<Eigen::Vector3d> run;
    const size_t first_piece = o.pieces.size();
    auto flush = [&] {
      if (run.size() >= 2) o.pieces.push_back(hs::ToStrand(run));
      run.clear();
    };
    for (size_t k = 0; k < p.size(); ++k) {
      if (!keep[k]) {
        flush();
        continue;
      }
      run.push_back(p[k] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    flush();
    for (size_t k = first_piece + 1; k < o.pieces.size(); ++k) o.truth_pairs.emplace_back(int(k - 1), int(k));
  }
  std::vector<int> perm(o.pieces.size()), where(o.pieces.size());
  for (size_t i = 0; i < perm.size(); ++i) perm[i] = int(i);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Strand> shuffled(o.pieces.size());
  for (size_t i = 0; i < perm.size(); ++i) shuffled[i] = o.pieces[size_t(perm[i])], where[size_t(perm[i])] = int(i);
  o.pieces = std::move(shuffled);
  for (auto& [a, b] : o.truth_pairs) a = where[size_t(a)], b = where[size_t(b)];
  return o;
}

// Algebraic least-squares sphere through the true roots: the scalp the kSkull classification reads
// (in the pipeline it is the skull stage's).
hs::Sphere RootSphere(const std::vector<Strand>& truth) {
  Eigen::MatrixXd a(truth.size(), 4);
  Eigen::VectorXd b(truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    const auto& r = truth[i].points.front();
    a.row(Eigen::Index(i)) << 2 * r[0], 2 * r[1], 2 * r[2], 1;
    b[Eigen::Index(i)] = double(r[0]) * r[0] + double(r[1]) * r[1] + double(r[2]) * r[2];
  }
  const Eigen::Vector4d x = a.colPivHouseholderQr().solve(b);
  hs::Sphere s;
  s.centre_m = x.head<3>();
  s.radius_m = std::sqrt(std::max(0.0, x[3] + s.centre_m.squaredNorm()));
  return s;
}

struct Row {
  hair::eval::ConnectionAccuracySummary acc;
  hs::ConnectionSummary sum;
  size_t exact_right = 0, exact_missed = 0;  // against the cuts' own pairs
};

Row Run(const hs::ConnectionOptions& o, const Occluded& occ, const std::optional<hs::Sphere>& skull) {
  auto r = hs::ConnectPieces(o, occ.pieces, skull);
  if (!r.ok()) {
    std::fprintf(stderr, "connect: %s\n", r.status().ToString().c_str());
    std::exit(1);
  }
  std::vector<std::pair<int, int>> pairs;
  for (const auto& c : r->connections) pairs.emplace_back(c.from, c.to);
  auto acc = hair::eval::MeasureConnectionAccuracy(hair::eval::ConnectionAccuracyOptions(), occ.pieces, pairs, occ.truth);
  if (!acc.ok()) {
    std::fprintf(stderr, "accuracy: %s\n", acc.status().ToString().c_str());
    std::exit(1);
  }
  Row row{*acc, r->summary};
  std::set<std::pair<int, int>> made(pairs.begin(), pairs.end());
  for (const auto& p : occ.truth_pairs) (made.count(p) ? row.exact_right : row.exact_missed)++;
  return row;
}

void Print(const char* label, const Row& r) {
  std::printf("%-44s %6zu %6zu %6zu %7.3f %6zu %6zu %7.3f %8zu %8.3f | exact %7.3f %7.3f\n", label, r.sum.strands_after, r.acc.made, r.acc.right,
              r.acc.right_share, r.acc.should, r.acc.missed, r.acc.missed_share, r.sum.pieces_unconnected, r.sum.time_s,
              r.acc.made ? double(r.exact_right) / double(r.acc.made) : 0.0,
              double(r.exact_missed) / double(std::max<size_t>(1, r.exact_right + r.exact_missed)));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"strand_curves_bench: connection accuracy and the strand stages' time on synthetic occlusions"};
  std::string truth_path;
  size_t strands = 3500;
  double cut_share = 0.5, gap_min_mm = 5, gap_max_mm = 30, noise_mm = 1;
  int max_gaps = 2;
  unsigned seed = 1;
  bool sweep = true, variants = true;
  app.add_option("--truth", truth_path, "true strands, .hair in the rig frame (metres)")->required()->check(CLI::ExistingFile);
  app.add_option("--strands", strands, "true strands drawn at random");
  app.add_option("--cut-share", cut_share, "share of them cut");
  app.add_option("--max-gaps", max_gaps, "gaps per cut strand, 1..N")->check(CLI::Range(1, 5));
  app.add_option("--gap-min-mm", gap_min_mm, "shortest gap, mm");
  app.add_option("--gap-max-mm", gap_max_mm, "longest gap, mm");
  app.add_option("--noise-mm", noise_mm, "Gaussian noise per coordinate, mm (sigma)");
  app.add_option("--seed", seed, "random seed");
  app.add_flag("!--no-sweep", sweep, "skip the gate sweep");
  app.add_flag("!--only-time", variants, "time the stages only");
  CLI11_PARSE(app, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  auto truth_all = hair::ReadStrandFile(truth_path);
  if (!truth_all.ok()) return std::fprintf(stderr, "%s\n", truth_all.status().ToString().c_str()), 1;
  const Occluded occ = MakeOcclusions(*truth_all, strands, cut_share, max_gaps, gap_min_mm * 1e-3, gap_max_mm * 1e-3, noise_mm * 1e-3, seed);
  const hs::Sphere skull = RootSphere(occ.truth);
  std::printf("# %s: %zu true strands drawn (of %zu), %zu cut by %zu gaps of %.0f-%.0f mm, noise %.1f mm per axis -> %zu pieces; seed %u\n",
              truth_path.c_str(), occ.truth.size(), truth_all->size(), occ.cut_strands, occ.gaps, gap_min_mm, gap_max_mm, noise_mm, occ.pieces.size(),
              seed);
  std::printf("# skull for kSkull: sphere through the true roots, centre (%.1f, %.1f, %.1f) mm, radius %.1f mm\n", skull.centre_m.x() * 1e3,
              skull.centre_m.y() * 1e3, skull.centre_m.z() * 1e3, skull.radius_m * 1e3);
  std::printf("%-44s %6s %6s %6s %7s %6s %6s %7s %8s %8s\n", "variant", "after", "made", "right", "right%", "should", "missed", "missed%", "unconn",
              "time s");
  if (!variants) sweep = false;
  if (variants) {
    auto acc = hair::eval::MeasureConnectionAccuracy(hair::eval::ConnectionAccuracyOptions(), occ.pieces, occ.truth_pairs, occ.truth);
    std::printf("%-44s %6s %6zu %6zu %7.3f %6zu %6zu %7.3f\n", "oracle (the cuts' own pairs)", "", acc->made, acc->right, acc->right_share,
                acc->should, acc->missed, acc->missed_share);
  }
  const hs::ConnectionOptions defaults;
  if (variants) Print("defaults (no classification)", Run(defaults, occ, skull));
  if (variants) {
    hs::ConnectionOptions o;
    o.classification = hs::PieceClassification::kSkull;
    Print("defaults but skull classification", Run(o, occ, skull));
    o.classification = hs::PieceClassification::kHeight;
    Print("defaults but (4.5) height classification", Run(o, occ, std::nullopt));
  }
  if (variants) {
    hs::ConnectionOptions thesis;
    thesis.max_gap_m = 0.2;
    thesis.max_angle_deg = thesis.max_offset_deg = 180;
    thesis.plane_weight = true;
    Print("thesis-like: (4.5), plane weight, no gates", Run(thesis, occ, std::nullopt));
    thesis.classification = hs::PieceClassification::kSkull;
    Print("thesis-like gates, skull classification", Run(thesis, occ, skull));
  }
  if (sweep) {
    for (double gap : {0.01, 0.02, 0.035, 0.05, 0.08}) {
      hs::ConnectionOptions o;
      o.max_gap_m = gap;
      char label[80];
      std::snprintf(label, sizeof(label), "max_gap %.0f mm", gap * 1e3);
      Print(label, Run(o, occ, skull));
    }
    for (double angle : {10.0, 20.0, 35.0, 50.0, 90.0, 180.0}) {
      hs::ConnectionOptions o;
      o.max_angle_deg = o.max_offset_deg = angle;
      char label[80];
      std::snprintf(label, sizeof(label), "max_angle = max_offset %.0f deg", angle);
      Print(label, Run(o, occ, skull));
    }
    for (double angle : {15.0, 25.0, 35.0, 50.0, 180.0}) {
      hs::ConnectionOptions o;
      o.max_offset_deg = angle;
      char label[80];
      std::snprintf(label, sizeof(label), "max_offset %.0f deg (angle 50)", angle);
      Print(label, Run(o, occ, skull));
    }
    for (double window : {0.004, 0.006, 0.010, 0.015}) {
      hs::ConnectionOptions o;
      o.end_window_m = window;
      char label[80];
      std::snprintf(label, sizeof(label), "end_window %.0f mm", window * 1e3);
      Print(label, Run(o, occ, skull));
    }
    {
      hs::ConnectionOptions o;
      o.plane_weight = true;
      Print("plane weight (4.6), (4.9)", Run(o, occ, skull));
    }
    for (auto [a, b, g] : std::vector<std::array<double, 3>>{{0.1, 0.005, 1}, {0.02, 0.005, 1}, {0.01, 0.02, 1}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}}) {
      hs::ConnectionOptions o;
      o.alpha_rad = a, o.beta_m = b, o.gamma_per_m = g;
      char label[80];
      std::snprintf(label, sizeof(label), "weight alpha %.3g beta %.3g gamma %.3g", a, b, g);
      Print(label, Run(o, occ, skull));
    }
  }

  // The stages' time on these pieces, and the merge of 4 views: every true strand seen by two
  // views at random, each copy with its own noise, smoothed first.
  hair::Stopwatch watch;
  auto connected = hs::ConnectPieces(defaults, occ.pieces, skull);
  const double connect_s = watch.ElapsedS();
  watch.Restart();
  auto smoothed = hs::SmoothStrands(hs::SmoothingOptions(), connected->strands);
  const double smooth_s = watch.ElapsedS();
  std::mt19937 rng(seed + 1);
  std::normal_distribution<double> noise(0, noise_mm * 1e-3);
  std::vector<std::vector<Strand>> views(4);
  for (size_t i = 0; i < smoothed->strands.size(); ++i) {
    const int v0 = int(rng() % 4), v1 = (v0 + 1 + int(rng() % 3)) % 4;
    for (int v : {v0, v1}) {
      Strand s = smoothed->strands[i];
      for (auto& p : s.points)
        for (auto& c : p) c += float(noise(rng));
      views[size_t(v)].push_back(s);
    }
  }
  watch.Restart();
  auto merged = hs::MergeViews(hs::MergeOptions(), views);
  const double merge_s = watch.ElapsedS();
  std::printf("# time: connection %.3f s (%zu pieces), smoothing %.3f s (%zu strands), merge %.3f s (4 views, %zu strands); total %.3f s\n",
              connect_s, occ.pieces.size(), smooth_s, smoothed->strands.size(), merge_s, merged->summary.strands_in, connect_s + smooth_s + merge_s);
  std::printf("# connection: %s\n# smoothing: %s\n# merge: %s\n", connected->summary.BriefReport().c_str(), smoothed->summary.BriefReport().c_str(),
              merged->summary.BriefReport().c_str());
  return 0;
}
