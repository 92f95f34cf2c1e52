// CompareStrands's time on a full head: 30,000 true strands of 100 points against 5,000 estimated
// ones, beside the search it replaced (every point's whole radius searched, per threshold).
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>

#include "common/geometry/nearest_points.h"
#include "common/io/hair_format.h"
#include "server/eval/strand_metrics.h"

namespace {

// Process CPU time, seconds: the figure that does not depend on what else the machine runs (one thread).
double Now() { return double(std::clock()) / CLOCKS_PER_SEC; }

// Wavy strands from roots on the upper half of a 10 cm sphere, falling 25 cm.
std::vector<hair::Strand> Head(int strands, int points, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<hair::Strand> out;
  for (int s = 0; s < strands; ++s) {
    const double phi = 2 * M_PI * u(rng), ct = u(rng);
    Eigen::Vector3d p(0.1 * std::sqrt(1 - ct * ct) * std::cos(phi), 0.1 * ct, 0.1 * std::sqrt(1 - ct * ct) * std::sin(phi));
    const Eigen::Vector3d out_dir = p.normalized(), side = out_dir.cross(Eigen::Vector3d::UnitY()).normalized();
    const double step = 0.25 / (points - 1), phase = 2 * M_PI * u(rng);
    hair::Strand st;
    for (int k = 0; k < points; ++k) {
      const double f = double(k) / (points - 1);
      const Eigen::Vector3d dir = (out_dir * (1 - f) * 0.8 - Eigen::Vector3d::UnitY() * f).normalized();
      p += step * dir + 0.0005 * std::sin(phase + 0.5 * k) * side;
      st.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    }
    out.push_back(std::move(st));
  }
  return out;
}

struct Oriented {
  std::vector<Eigen::Vector3f> p, t;
};
Oriented Orient(const std::vector<hair::Strand>& strands) {
  Oriented o;
  for (const auto& raw : strands) {
    const hair::Strand s = hair::eval::ResampleStrand(raw, 0.001);
    const size_t n = s.points.size();
    for (size_t i = 0; n >= 2 && i < n; ++i) {
      const auto &a = s.points[i == 0 ? 0 : i - 1], &b = s.points[i + 1 == n ? n - 1 : i + 1];
      o.p.emplace_back(s.points[i][0], s.points[i][1], s.points[i][2]);
      o.t.push_back(Eigen::Vector3f(b[0] - a[0], b[1] - a[1], b[2] - a[2]).normalized());
    }
  }
  return o;
}

// The search CompareStrands used before: the whole ball, per point and threshold.
double RadiusOnly(const Oriented& from, const Oriented& to, const hair::NearestPoints& tree, double d, double deg) {
  const float c = float(std::cos(deg * M_PI / 180));
  size_t m = 0;
  std::vector<uint32_t> idx;
  for (size_t i = 0; i < from.p.size(); ++i) {
    tree.WithinRadius(from.p[i], float(d), &idx);
    for (uint32_t j : idx)
      if (std::abs(from.t[i].dot(to.t[j])) >= c) {
        ++m;
        break;
      }
  }
  return double(m) / double(from.p.size());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"strand_metrics_bench: CompareStrands on a full head"};
  int truth_n = 30000, est_n = 5000, points = 100;
  double noise_mm = 1.0;
  std::string truth_file;
  bool old = false;
  app.add_option("--truth-strands", truth_n, "synthetic true strands");
  app.add_option("--points", points, "points per synthetic strand");
  app.add_option("--estimate-strands", est_n, "estimated strands: true ones moved by noise");
  app.add_option("--noise-mm", noise_mm, "Gaussian noise on the estimate's points, mm");
  app.add_option("--truth", truth_file, "instead of the synthetic head: a strand file (.hair, metres)");
  app.add_flag("--old", old, "also time the radius-only search, on the precision side");
  CLI11_PARSE(app, argc, argv);
  std::vector<hair::Strand> truth;
  if (truth_file.empty()) {
    truth = Head(truth_n, points, 1);
  } else {
    auto r = hair::ReadStrandFile(truth_file);
    if (!r.ok()) return std::fprintf(stderr, "%s\n", r.status().ToString().c_str()), 2;
    truth = std::move(r).value();
  }
  std::mt19937_64 rng(2);
  std::normal_distribution<float> g(0, float(noise_mm * 1e-3));
  std::vector<hair::Strand> est;
  for (int s = 0; s < est_n && s < int(truth.size()); ++s) {
    hair::Strand e = truth[size_t(s) * truth.size() / size_t(est_n)];
    for (auto& p : e.points)
      for (float& c : p) c += g(rng);
    est.push_back(std::move(e));
  }
  double t0 = Now();
  auto r = hair::eval::CompareStrands({}, est, truth);
  const double t_compare = Now() - t0;
  if (!r.ok()) return std::fprintf(stderr, "%s\n", r.status().ToString().c_str()), 2;
  std::printf("%zu true strands (%zu points at 1 mm), %zu estimated (%zu points)\n", r->truth_strands, r->truth_points, r->estimate_strands,
              r->estimate_points);
  std::printf("CompareStrands: %.2f s CPU; %s\n", t_compare, r->BriefReport().c_str());
  t0 = Now();
  const Oriented e = Orient(est), t = Orient(truth);
  const double t_orient = Now() - t0;
  t0 = Now();
  const hair::NearestPoints t_tree(t.p), e_tree(e.p);
  std::printf("  of which resampling %.2f s, two kd-trees %.2f s (CPU)\n", t_orient, Now() - t0);
  if (old) {
    t0 = Now();
    double p[3];
    const double th[3][2] = {{0.002, 20}, {0.003, 30}, {0.004, 40}};
    for (int k = 0; k < 3; ++k) p[k] = RadiusOnly(e, t, t_tree, th[k][0], th[k][1]);
    std::printf("radius-only search, precision side only (%zu queries x 3): %.2f s CPU; P %.3f %.3f %.3f\n", e.p.size(), Now() - t0, p[0], p[1],
                p[2]);
  }
  return 0;
}
