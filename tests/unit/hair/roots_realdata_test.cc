// Hidden root parts grown back on real hair: the CT2Hair bangs in ../shared/data/hair (CC BY-NC,
// not shipped), 100 strands scanned from a real wig on its mannequin head. The first 40% of every
// strand is hidden (cut off), as other hair hides a root part from the cameras. AttachRoots grows
// the hidden parts back from the cut strands alone onto a scalp sphere fitted to the mannequin
// head, along each path (flow, the default, and curve), and the grown parts are scored against
// the whole real strands as hair-eval strands scores a reconstruction.
//
// What it shows: the mannequin's scalp is not a sphere (the true roots lie from 22 mm inside to
// 21 mm outside the fitted one), and that misfit decides most of the error. On these sparse, short
// bangs with nothing seen over the hidden parts, the flow path is no better than the curve: over
// all strands its parts are less precise (it runs longer toward a scalp that is not there); where
// a true root lies within 3 mm of the sphere, about as precise, with its roots nearer the true ones.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <functional>

#include "common/geometry/ellipsoid.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "server/eval/strand_metrics.h"
#include "server/hair/roots.h"
#include "server/hair/smoothing.h"
#include "server/hair/spline.h"
#include "tests/support/test_data.h"

namespace hair::strands {
namespace {

std::vector<Eigen::Vector3d> Points(const Strand& s, double scale = 1) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : s.points) p.push_back(scale * Eigen::Vector3d(q[0], q[1], q[2]));
  return p;
}

// The least-squares sphere through points: |p|^2 = 2 c.p + (r^2 - |c|^2).
Ellipsoid FitSphere(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::MatrixXd a(long(pts.size()), 4);
  Eigen::VectorXd b(long(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    a.row(long(i)) << 2 * pts[i].transpose(), 1;
    b(long(i)) = pts[i].squaredNorm();
  }
  const Eigen::Vector4d x = a.colPivHouseholderQr().solve(b);
  const Eigen::Vector3d c = x.head<3>();
  return {c, Eigen::Vector3d::Constant(std::sqrt(x(3) + c.squaredNorm()))};
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Scene {
  std::vector<Strand> truth;  // metres, resampled every 1 mm
  std::vector<Strand> cut;    // each truth strand without its first 40%
  Ellipsoid scalp;
};

// Skips (returns false) when the data is missing.
bool LoadScene(Scene* scene) {
  const auto hair_file = testing::TestDataFile("hair/Bangs_100.hair");
  const auto head_file = testing::TestDataFile("hair/Bangs_head.ply");
  if (hair_file.empty() || head_file.empty()) return false;
  auto bytes = ReadFileBytes(hair_file);
  EXPECT_TRUE(bytes.ok());
  auto hair = ParseHair(*bytes, hair_file.string());
  EXPECT_TRUE(hair.ok()) << hair.status().ToString();
  auto head = ReadPly(head_file);
  EXPECT_TRUE(head.ok()) << head.status().ToString();
  if (!hair.ok() || !head.ok()) return false;
  std::vector<Eigen::Vector3d> roots;
  for (const Strand& s : hair->ToStrands()) {
    const std::vector<Eigen::Vector3d> p = Points(s, 1e-3);  // the file is in millimetres
    const std::vector<Eigen::Vector3d> r = ResampleByArcLength(p, std::max(2, int(PolylineLength(p) / 0.001) + 1));
    scene->truth.push_back(ToStrand(r));
    scene->cut.push_back(ToStrand(std::vector<Eigen::Vector3d>(r.begin() + long(0.4 * double(r.size())), r.end())));
    roots.push_back(r.front());
  }
  std::vector<Eigen::Vector3d> near_roots;
  for (const auto& v : head->cloud.points) {
    const Eigen::Vector3d x = 1e-3 * v.cast<double>();
    if (std::any_of(roots.begin(), roots.end(), [&](const Eigen::Vector3d& r) { return (x - r).norm() < 0.03; })) near_roots.push_back(x);
  }
  EXPECT_GT(near_roots.size(), 50u);
  scene->scalp = FitSphere(near_roots);
  return true;
}

struct Grown {
  size_t extended = 0;
  std::vector<Strand> parts;   // the grown root parts alone
  std::vector<size_t> source;  // per part, its strand
  std::vector<double> root_error_m;
};

Grown Grow(RootPath path, const Scene& scene) {
  RootOptions o;
  o.path = path;
  auto r = AttachRoots(o, scene.cut, scene.scalp);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  Grown g;
  if (!r.ok()) return g;
  g.extended = r->summary.extended;
  for (size_t i = 0; i < r->strands.size(); ++i) {
    if (r->outcome[i] != RootOutcome::kExtended) continue;
    const std::vector<Eigen::Vector3d> p = Points(r->strands[i]);
    std::vector<Eigen::Vector3d> part{p[0]};
    double arc = 0;
    for (size_t k = 1; k < p.size() && arc < r->extrapolated_root_m[i] - 1e-9; ++k) {
      arc += (p[k] - p[k - 1]).norm();
      part.push_back(p[k]);
    }
    g.parts.push_back(ToStrand(part));
    g.source.push_back(r->source[i]);
    g.root_error_m.push_back((p[0] - Points(scene.truth[r->source[i]]).front()).norm());
  }
  return g;
}

// Precision of the grown parts (all, or those of strands `keep` accepts) at (2 mm, 20°) and (4 mm, 40°).
std::pair<double, double> Precision(const Grown& g, const Scene& scene, const std::function<bool(size_t)>& keep) {
  std::vector<Strand> parts;
  for (size_t j = 0; j < g.parts.size(); ++j)
    if (keep(g.source[j])) parts.push_back(g.parts[j]);
  auto score = eval::CompareStrands(eval::StrandMetricsOptions(), parts, scene.truth);
  EXPECT_TRUE(score.ok()) << score.status().ToString();
  if (!score.ok()) return {0, 0};
  return {score->scores[0].precision, score->scores[2].precision};
}

TEST(RootsRealData, HiddenRootPartsOfRealBangsGrowBackOntoTheScalp) {
  Scene scene;
  if (!LoadScene(&scene)) GTEST_SKIP() << testing::TestDataMissing("hair/Bangs_100.hair and hair/Bangs_head.ply");
  ASSERT_EQ(scene.cut.size(), 100u);
  const Ellipsoid& s = scene.scalp;
  auto height = [&](size_t i) { return NearestOnEllipsoid(s.centre_m, s.semi_axes_m, Points(scene.truth[i]).front()).signed_distance_m; };
  std::vector<double> root_height;
  for (size_t i = 0; i < scene.truth.size(); ++i) root_height.push_back(height(i));
  std::printf("scalp sphere radius %.1f mm; true roots %.1f to %.1f mm off it (median %.1f)\n", s.semi_axes_m.x() * 1e3,
              *std::min_element(root_height.begin(), root_height.end()) * 1e3, *std::max_element(root_height.begin(), root_height.end()) * 1e3,
              Median(root_height) * 1e3);
  auto on_scalp = [&](size_t i) { return std::abs(root_height[i]) <= 0.003; };
  for (const RootPath path : {RootPath::kCurve, RootPath::kFlow}) {
    const Grown g = Grow(path, scene);
    std::vector<double> err_on;
    for (size_t j = 0; j < g.parts.size(); ++j)
      if (on_scalp(g.source[j])) err_on.push_back(g.root_error_m[j]);
    const auto all = Precision(g, scene, [](size_t) { return true; });
    const auto on = Precision(g, scene, on_scalp);
    std::printf(
        "%s: %zu of 100 grown; precision %.3f at (2 mm, 20 deg), %.3f at (4 mm, 40 deg), root %.1f mm from the true one (median); "
        "the %zu whose true root is within 3 mm of the sphere: %.3f, %.3f, root %.1f mm\n",
        RootPathName(path), g.extended, all.first, all.second, Median(g.root_error_m) * 1e3, err_on.size(), on.first, on.second,
        Median(err_on) * 1e3);
    // Most strands reach the scalp, and what grows lies mostly along the real hair.
    EXPECT_GE(g.extended, 55u) << RootPathName(path);
    EXPECT_GE(all.second, 0.4) << RootPathName(path);
    EXPECT_LT(Median(g.root_error_m), 0.025) << RootPathName(path);
    // Where the sphere is the scalp, the grown parts lie along the hair and end near the true roots.
    ASSERT_GE(err_on.size(), 10u) << RootPathName(path);
    EXPECT_GE(on.second, 0.7) << RootPathName(path);
    EXPECT_GE(on.first, 0.45) << RootPathName(path);
    EXPECT_LT(Median(err_on), 0.015) << RootPathName(path);
  }
}

}  // namespace
}  // namespace hair::strands
