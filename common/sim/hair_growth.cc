#include "common/sim/hair_growth.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <unordered_map>

namespace hair::sim {

Result<HairStyle> ParseHairStyle(const std::string& name) {
  if (name == "straight") return HairStyle::kStraight;
  if (name == "wavy") return HairStyle::kWavy;
  if (name == "curly") return HairStyle::kCurly;
  return InvalidArgument("unknown hair style '" + name + "'; expected straight, wavy or curly");
}

const char* HairStyleName(HairStyle s) {
  switch (s) {
    case HairStyle::kStraight: return "straight";
    case HairStyle::kWavy: return "wavy";
    case HairStyle::kCurly: return "curly";
  }
  return "?";
}

Status ClumpOptions::Validate() const {
  if (!(clump_radius_m == 0 || (clump_radius_m >= 0.0005 && clump_radius_m <= 0.1)))
    return InvalidArgument("hair: clumps.clump_radius_m must be 0 (auto) or 0.5 mm..0.1 m, got " + std::to_string(clump_radius_m));
  if (!(clump_tip >= 0 && clump_tip <= 1)) return InvalidArgument("hair: clumps.clump_tip must be 0..1, got " + std::to_string(clump_tip));
  if (!(clump_exponent >= 0.1 && clump_exponent <= 10))
    return InvalidArgument("hair: clumps.clump_exponent must be 0.1..10, got " + std::to_string(clump_exponent));
  if (!(frizz_m >= 0 && frizz_m <= 0.01)) return InvalidArgument("hair: clumps.frizz_m must be 0..0.01 m, got " + std::to_string(frizz_m));
  if (!(flyaway_fraction >= 0 && flyaway_fraction <= 1))
    return InvalidArgument("hair: clumps.flyaway_fraction must be 0..1, got " + std::to_string(flyaway_fraction));
  if (!(flyaway_m >= 0 && flyaway_m <= 0.2)) return InvalidArgument("hair: clumps.flyaway_m must be 0..0.2 m, got " + std::to_string(flyaway_m));
  if (!(length_variation >= 0 && length_variation <= 0.5))
    return InvalidArgument("hair: clumps.length_variation must be 0..0.5, got " + std::to_string(length_variation));
  if (!(brightness_sigma >= 0 && brightness_sigma <= 1))
    return InvalidArgument("hair: clumps.brightness_sigma must be 0..1, got " + std::to_string(brightness_sigma));
  if (!(hue_sigma >= 0 && hue_sigma <= 0.5)) return InvalidArgument("hair: clumps.hue_sigma must be 0..0.5, got " + std::to_string(hue_sigma));
  return Status::Ok();
}

Status HairOptions::Validate() const {
  if (num_strands < 1 || num_strands > 200000) return InvalidArgument("hair: num_strands must be 1..200000, got " + std::to_string(num_strands));
  if (strands_per_guide < 1 || strands_per_guide > 10000)
    return InvalidArgument("hair: strands_per_guide must be 1..10000, got " + std::to_string(strands_per_guide));
  HAIR_RETURN_IF_ERROR(clumps.Validate());
  if (length_m < 0.01 || length_m > 1.0) return InvalidArgument("hair: length_m must be 0.01..1.0 m");
  if (step_m < 0.0005 || step_m > length_m / 3) return InvalidArgument("hair: step_m must be 0.5 mm..length/3");
  if (curl_radius_m < 0 || curl_radius_m > 0.05) return InvalidArgument("hair: curl_radius_m must be 0..0.05 m");
  if (curl_period_m < 0.005) return InvalidArgument("hair: curl_period_m must be at least 5 mm");
  if (wave_amplitude_m < 0 || wave_amplitude_m > 0.05) return InvalidArgument("hair: wave_amplitude_m must be 0..0.05 m");
  if (wave_period_m < 0.005) return InvalidArgument("hair: wave_period_m must be at least 5 mm");
  if (droop_per_m < 0 || droop_per_m > 200) return InvalidArgument("hair: droop_per_m must be 0..200");
  if (fibre_radius_m <= 0 || fibre_radius_m > 5e-4) return InvalidArgument("hair: fibre_radius_m must be in (0, 0.5 mm]");
  if (wisp_radius_m < fibre_radius_m || wisp_radius_m > 5e-3) return InvalidArgument("hair: wisp_radius_m must be fibre_radius_m..5 mm");
  if (!(color.minCoeff() >= 0 && color.maxCoeff() <= 1)) return InvalidArgument("hair: color channels must be 0..1");
  return Status::Ok();
}

size_t HairModel::NumPoints() const {
  size_t n = 0;
  for (const auto& s : strands) n += s.points.size();
  return n;
}

namespace {

constexpr double kMarginM = 0.002;  // hair keeps at least this far off the collision ellipsoid
constexpr int kMaxStrands = 200000;

struct Root {
  Eigen::Vector3d p, n;
};

// Area-uniform points on the scalp triangles of the head.
class ScalpSampler {
 public:
  explicit ScalpSampler(const Head& head) : head_(head) {
    const auto& m = head.mesh;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
      if (!head.scalp_triangle[t]) continue;
      const auto& tr = m.triangles[t];
      total_ += 0.5 * (m.vertices[tr[1]] - m.vertices[tr[0]]).cross(m.vertices[tr[2]] - m.vertices[tr[0]]).norm();
      cdf_.push_back(total_);
      tris_.push_back(t);
    }
  }
  double Area() const { return total_; }
  bool Empty() const { return !(total_ > 0); }
  Root Sample(std::mt19937_64& rng) const {
    std::uniform_real_distribution<double> u(0, 1);
    const auto& m = head_.mesh;
    size_t k = size_t(std::lower_bound(cdf_.begin(), cdf_.end(), u(rng) * total_) - cdf_.begin());
    const auto& tr = m.triangles[tris_[std::min(k, tris_.size() - 1)]];
    double a = u(rng), b = u(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    Eigen::Vector3d p0 = m.vertices[tr[0]].cast<double>(), p1 = m.vertices[tr[1]].cast<double>(), p2 = m.vertices[tr[2]].cast<double>();
    Eigen::Vector3d n = (head_.vertex_normals[tr[0]] + head_.vertex_normals[tr[1]] + head_.vertex_normals[tr[2]]).cast<double>().normalized();
    return {p0 + a * (p1 - p0) + b * (p2 - p0), n};
  }

 private:
  const Head& head_;
  std::vector<double> cdf_;
  std::vector<size_t> tris_;
  double total_ = 0;
};

// Guide roots hashed in cubes of the clump radius: the nearest within that radius is in the 27
// cubes around a point.
class GuideGrid {
 public:
  GuideGrid(double cell_m) : cell_(cell_m) {}
  void Add(int id, const Eigen::Vector3d& p) {
    Eigen::Vector3i c = Cell(p);
    cells_[Key(c.x(), c.y(), c.z())].push_back({id, p});
  }
  // The nearest guide within radius_m (<= the cell size) of p, or -1.
  int Nearest(const Eigen::Vector3d& p, double radius_m) const {
    Eigen::Vector3i c = Cell(p);
    int best = -1;
    double best_d2 = radius_m * radius_m;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(Key(c.x() + dx, c.y() + dy, c.z() + dz));
          if (it == cells_.end()) continue;
          for (const auto& [id, q] : it->second) {
            double d2 = (q - p).squaredNorm();
            if (d2 <= best_d2) {
              best_d2 = d2;
              best = id;
            }
          }
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const { return (p / cell_).array().floor().cast<int>(); }
  static int64_t Key(int x, int y, int z) {
    const int64_t o = 1 << 20;
    return ((int64_t(x) + o) << 42) | ((int64_t(y) + o) << 21) | (int64_t(z) + o);
  }
  double cell_;
  std::unordered_map<int64_t, std::vector<std::pair<int, Eigen::Vector3d>>> cells_;
};

// Cumulative arc length at each point of a polyline.
std::vector<double> ArcLengths(const std::vector<Eigen::Vector3d>& pts) {
  std::vector<double> arc(pts.size(), 0.0);
  for (size_t i = 1; i < pts.size(); ++i) arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).norm();
  return arc;
}

// The point at arc length s along pts (beyond the end: straight on along the last segment).
Eigen::Vector3d AtArc(const std::vector<Eigen::Vector3d>& pts, const std::vector<double>& arc, double s) {
  if (pts.size() == 1) return pts[0];
  size_t k = size_t(std::upper_bound(arc.begin(), arc.end(), s) - arc.begin());
  k = std::clamp<size_t>(k, 1, pts.size() - 1);
  double seg = arc[k] - arc[k - 1];
  double t = seg > 0 ? (s - arc[k - 1]) / seg : 0.0;
  return pts[k - 1] + t * (pts[k] - pts[k - 1]);
}

Strand ToStrand(const std::vector<Eigen::Vector3d>& pts) {
  Strand s;
  s.points.reserve(pts.size());
  for (const auto& p : pts) s.points.push_back({float(p.x()), float(p.y()), float(p.z())});
  return s;
}

std::vector<Eigen::Vector3d> ToPoints(const Strand& s) {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(s.points.size());
  for (const auto& p : s.points) pts.emplace_back(p[0], p[1], p[2]);
  return pts;
}

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Vector3d v(g(rng), g(rng), g(rng));
  return v.norm() > 1e-9 ? v.normalized() : Eigen::Vector3d::UnitX();
}

// Lognormal brightness (half shared by the clump, half the strand's) and a red/blue hue tilt.
Eigen::Vector3f StrandAlbedo(const ClumpOptions& o, const Eigen::Vector3d& color, double clump_normal, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  double b = std::exp(o.brightness_sigma * M_SQRT1_2 * (clump_normal + g(rng)));
  double h = std::exp(o.hue_sigma * g(rng));
  Eigen::Vector3d a = b * color.cwiseProduct(Eigen::Vector3d(h, 1.0, 1.0 / h));
  return a.cwiseMax(0.0).cwiseMin(1.0).cast<float>();
}

// One guide as children see it: its shape (possibly continued past the rendered tip), the arc
// lengths along that shape and the rendered length.
struct GuideShape {
  std::vector<Eigen::Vector3d> pts;
  std::vector<double> arc;
  double length_m = 0;   // rendered guide length
  double spacing_m = 0;  // mean point spacing of the rendered guide
};

// A child of guide g rooted at root: the guide's shape moved by the root offset, pulled back
// toward the guide by the clump profile, plus frizz (and, for a flyaway, a drift off the clump).
std::vector<Eigen::Vector3d> MakeChild(const Head& head, const ClumpOptions& o, const GuideShape& g, const Eigen::Vector3d& root, bool flyaway,
                                       std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d offset = root - g.pts[0];
  const double length = g.length_m * (1 + o.length_variation * (2 * u(rng) - 1));
  // Frizz: two smooth sinusoids along the strand, on random axes, wavelengths 12..35 mm.
  const Eigen::Vector3d e1 = RandomUnit(rng), e2 = RandomUnit(rng);
  const double k1 = 2 * M_PI / (0.012 + 0.023 * u(rng)), k2 = 2 * M_PI / (0.012 + 0.023 * u(rng));
  const double ph1 = 2 * M_PI * u(rng), ph2 = 2 * M_PI * u(rng);
  const double frizz = o.frizz_m * (flyaway ? 3.0 : 1.0);
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
  if (flyaway) drift = o.flyaway_m * (0.5 + u(rng)) * (RandomUnit(rng) + EllipsoidNormal(head, root)).normalized();
  const double tip = flyaway ? 0.0 : o.clump_tip;

  // Arcs: the guide's own points up to the child's length (so that waves stay in phase), then
  // straight on at the guide's spacing if the child is longer than the shape, and the tip.
  std::vector<double> arcs;
  const double h = std::max(1e-4, g.spacing_m);
  for (double s : g.arc)
    if (s < length - 0.25 * h) arcs.push_back(s);
  for (double s = g.arc.back() + h; s < length - 0.25 * h; s += h) arcs.push_back(s);
  arcs.push_back(length);

  std::vector<Eigen::Vector3d> pts;
  pts.reserve(arcs.size());
  for (size_t i = 0; i < arcs.size(); ++i) {
    const double s = arcs[i];
    const double w = tip * std::pow(std::min(1.0, s / g.length_m), o.clump_exponent);
    const double f = s / length, f2 = f * f;
    Eigen::Vector3d p =
        AtArc(g.pts, g.arc, s) + (1 - w) * offset + frizz * f2 * (std::sin(k1 * s + ph1) * e1 + std::sin(k2 * s + ph2) * e2) + f2 * drift;
    if (i == 0)
      p = root;
    else
      PushOutOfHead(head, kMarginM, &p);
    pts.push_back(p);
  }
  return pts;
}

// Adds num_children children to a model that holds only guides, and fills the clump, guide and
// albedo of every strand. extended[g], when not empty, is guide g's shape continued past its
// rendered tip. The one child path of grown and placed hair.
Status AddChildren(const Head& head, const ClumpOptions& o, int num_children, const std::vector<std::vector<Eigen::Vector3d>>& extended,
                   uint64_t seed, HairModel* model) {
  const int num_guides = int(model->strands.size());
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> clump_normal(static_cast<size_t>(num_guides));
  for (double& c : clump_normal) c = g(rng);
  model->clump.resize(size_t(num_guides));
  model->guide.assign(size_t(num_guides), -1);
  model->strand_albedo.clear();
  for (int i = 0; i < num_guides; ++i) {
    model->clump[size_t(i)] = i;
    model->strand_albedo.push_back(StrandAlbedo(o, model->color, clump_normal[size_t(i)], rng));
  }
  if (num_children <= 0) return Status::Ok();

  ScalpSampler scalp(head);
  if (scalp.Empty()) return InvalidArgument("hair: the head has no scalp triangles to grow children on");
  std::vector<GuideShape> shapes(static_cast<size_t>(num_guides));
  int usable = 0;
  for (int i = 0; i < num_guides; ++i) {
    const Strand& s = model->strands[size_t(i)];
    if (s.points.size() < 2) continue;
    GuideShape& gs = shapes[size_t(i)];
    std::vector<Eigen::Vector3d> rendered = ToPoints(s);
    gs.length_m = ArcLengths(rendered).back();
    if (!(gs.length_m > 0)) continue;
    gs.spacing_m = gs.length_m / double(rendered.size() - 1);
    gs.pts = (size_t(i) < extended.size() && extended[size_t(i)].size() >= rendered.size()) ? extended[size_t(i)] : std::move(rendered);
    gs.arc = ArcLengths(gs.pts);
    ++usable;
  }
  if (usable == 0) return InvalidArgument("hair: no guide has two distinct points to grow children around");
  const double radius = o.clump_radius_m > 0 ? o.clump_radius_m : 1.5 * std::sqrt(scalp.Area() / usable);
  GuideGrid grid(radius);
  for (int i = 0; i < num_guides; ++i)
    if (!shapes[size_t(i)].pts.empty()) grid.Add(i, shapes[size_t(i)].pts[0]);

  model->strands.reserve(size_t(num_guides + num_children));
  const int64_t max_tries = 1000 + 200 * int64_t(num_children);
  int64_t tries = 0;
  for (int made = 0; made < num_children;) {
    if (++tries > max_tries)
      return FailedPrecondition("hair: only " + std::to_string(made) + " of " + std::to_string(num_children) +
                                " children found a scalp point within clump_radius_m = " + std::to_string(radius) +
                                " m of a guide root; raise clumps.clump_radius_m (0 = auto) or put the guides on the scalp");
    const Root r = scalp.Sample(rng);
    const int gi = grid.Nearest(r.p, radius);
    if (gi < 0) continue;
    const bool flyaway = u(rng) < o.flyaway_fraction;
    model->strands.push_back(ToStrand(MakeChild(head, o, shapes[size_t(gi)], r.p, flyaway, rng)));
    model->clump.push_back(gi);
    model->guide.push_back(gi);
    model->strand_albedo.push_back(StrandAlbedo(o, model->color, clump_normal[size_t(gi)], rng));
    ++made;
  }
  return Status::Ok();
}

// A frame perpendicular to the tangent t, stable along a strand.
void Perpendiculars(const Eigen::Vector3d& t, const Eigen::Vector3d& hint, Eigen::Vector3d* n, Eigen::Vector3d* b) {
  Eigen::Vector3d h = std::abs(t.dot(hint)) > 0.95 ? Eigen::Vector3d::UnitX() : hint;
  *n = t.cross(h).normalized();
  *b = t.cross(*n).normalized();
}

// A guide grown from root r to `steps` steps: combed, drooping, off the head, waved or curled.
std::vector<Eigen::Vector3d> GrowGuide(const Head& head, const HairOptions& o, const Root& r, int steps, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  // Combed down and back, in the scalp's tangent plane; the strand leaves the scalp at a low
  // angle, then droops under gravity.
  Eigen::Vector3d comb = Eigen::Vector3d(0.25 * g(rng), -0.45, -0.9);
  comb -= comb.dot(r.n) * r.n;
  if (comb.norm() < 1e-3) comb = Eigen::Vector3d(0, -1, 0) - r.n.y() * r.n;
  Eigen::Vector3d d = (0.3 * r.n + comb.normalized()).normalized();
  std::vector<Eigen::Vector3d> backbone{r.p};
  Eigen::Vector3d p = r.p;
  const double droop = o.droop_per_m * (0.8 + 0.4 * u(rng));
  const double standoff = kMarginM + 0.004 * u(rng);
  for (int i = 0; i < steps; ++i) {
    d = (d + droop * o.step_m * Eigen::Vector3d(0, -1, 0)).normalized();
    p += o.step_m * d;
    if (PushOutOfHead(head, standoff, &p)) {
      Eigen::Vector3d n = EllipsoidNormal(head, p);
      d = (d - std::min(0.0, d.dot(n)) * n).normalized();
    }
    backbone.push_back(p);
  }
  // Every child copies its guide's wave or curl. Waves of neighbouring clumps also line up, as
  // in real wavy hair: the wave phase is a function of height (one period per curl_period_m of
  // drop) plus a little jitter, so that clumps rooted higher or lower do not cross their
  // neighbours. Curls coil along the strand, each clump with its own phase (ringlets).
  const double wave_jitter = 0.5 * g(rng);
  const double curl_phase = 2 * M_PI * u(rng);
  const double amp = (o.style == HairStyle::kWavy ? o.wave_amplitude_m : o.curl_radius_m) * (0.8 + 0.4 * u(rng));
  std::vector<Eigen::Vector3d> out = backbone;
  if (o.style == HairStyle::kStraight) return out;
  for (size_t i = 1; i < backbone.size(); ++i) {
    Eigen::Vector3d t = (backbone[std::min(i + 1, backbone.size() - 1)] - backbone[i - 1]).normalized();
    Eigen::Vector3d n, b;
    Perpendiculars(t, r.n, &n, &b);
    double arc = double(i) * o.step_m;
    double ramp = std::min(1.0, arc / 0.02);  // roots stay on the scalp
    if (o.style == HairStyle::kWavy) {
      double ph = wave_jitter - 2 * M_PI * backbone[i].y() / o.wave_period_m;
      out[i] += ramp * amp * std::sin(ph) * n;
    } else {
      double ph = curl_phase + 2 * M_PI * arc / o.curl_period_m;
      out[i] += ramp * amp * (std::cos(ph) * n + std::sin(ph) * b);
    }
    PushOutOfHead(head, kMarginM, &out[i]);
  }
  return out;
}

}  // namespace

Result<HairModel> GrowHair(const Head& head, const HairOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  ScalpSampler scalp(head);
  if (scalp.Empty()) return InvalidArgument("hair: the head has no scalp triangles to grow hair on");
  const int num_guides = (o.num_strands + o.strands_per_guide - 1) / o.strands_per_guide;
  HairModel model;
  model.fibre_radius_m = o.fibre_radius_m;
  model.wisp_radius_m = o.wisp_radius_m;
  model.color = o.color;
  const double v = o.clumps.length_variation;
  std::vector<std::vector<Eigen::Vector3d>> extended;
  extended.reserve(size_t(num_guides));
  for (int i = 0; i < num_guides; ++i) {
    const Root r = scalp.Sample(rng);
    const double len = o.length_m * (1 + v * (2 * u(rng) - 1));
    const int steps = std::max(2, int(std::round(len / o.step_m)));
    // Grown past the guide's tip, so that its longer children follow its shape.
    const int grown = std::max(steps, int(std::round(len * (1 + v) / o.step_m)));
    std::vector<Eigen::Vector3d> shape = GrowGuide(head, o, r, grown, rng);
    model.strands.push_back(ToStrand(std::vector<Eigen::Vector3d>(shape.begin(), shape.begin() + steps + 1)));
    extended.push_back(std::move(shape));
  }
  HAIR_RETURN_IF_ERROR(AddChildren(head, o.clumps, o.num_strands - num_guides, extended, o.seed, &model));
  return model;
}

namespace {

// Algebraic least-squares sphere: |p|^2 = 2 c.p + (r^2 - |c|^2).
bool FitSphere(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* c, double* r) {
  if (pts.size() < 4) return false;
  Eigen::MatrixXd a(pts.size(), 4);
  Eigen::VectorXd b(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    a.row(i) << 2 * pts[i].x(), 2 * pts[i].y(), 2 * pts[i].z(), 1.0;
    b(i) = pts[i].squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  if (svd.singularValues()(3) < 1e-9 * svd.singularValues()(0)) return false;
  Eigen::Vector4d x = svd.solve(b);
  *c = x.head<3>();
  double r2 = x(3) + c->squaredNorm();
  if (r2 <= 0) return false;
  *r = std::sqrt(r2);
  return true;
}

}  // namespace

Status PlaceHairOptions::Validate() const {
  if (!(scale_to_m > 0 && scale_to_m <= 1))
    return InvalidArgument("hair scale_to_m must be in (0, 1] metres per file unit, got " + std::to_string(scale_to_m));
  if (!(fibre_radius_m > 0 && fibre_radius_m <= wisp_radius_m && wisp_radius_m <= 0.01))
    return InvalidArgument("hair radii must satisfy 0 < fibre_radius_m <= wisp_radius_m <= 0.01 m, got " + std::to_string(fibre_radius_m) + " and " +
                           std::to_string(wisp_radius_m));
  if (!(color.minCoeff() >= 0 && color.maxCoeff() <= 1)) return InvalidArgument("hair colour channels must be 0..1");
  if (!rig_from_file && !(file_up.norm() > 0 && file_front.norm() > 0 && std::abs(file_up.normalized().dot(file_front.normalized())) < 0.9))
    return InvalidArgument("hair: file_up and file_front must be non-zero and not parallel (at least 26 degrees apart)");
  if (children_per_guide < 0 || children_per_guide > 10000)
    return InvalidArgument("hair: children_per_guide must be 0..10000, got " + std::to_string(children_per_guide));
  return clumps.Validate();
}

Result<HairModel> PlaceHair(const Head& head, std::vector<Strand> strands, const PlaceHairOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (strands.empty()) return InvalidArgument("hair: the strand file holds no strands");
  HairModel model;
  model.fibre_radius_m = o.fibre_radius_m;
  model.wisp_radius_m = o.wisp_radius_m;
  model.color = o.color;
  for (auto& s : strands)
    for (auto& p : s.points)
      for (float& c : p) c *= float(o.scale_to_m);
  RigidTransform rig_from_file;
  double scale = 1.0;
  Eigen::Vector3d file_centre = Eigen::Vector3d::Zero();
  if (o.rig_from_file) {
    rig_from_file = *o.rig_from_file;
  } else {
    std::vector<Eigen::Vector3d> roots;
    for (const auto& s : strands)
      if (!s.points.empty()) roots.emplace_back(s.points[0][0], s.points[0][1], s.points[0][2]);
    double radius = 0;
    if (!FitSphere(roots, &file_centre, &radius) || radius > 1.0) {
      // Too few or coplanar roots: use their centroid, one head radius below the topmost root.
      file_centre.setZero();
      for (const auto& r : roots) file_centre += r;
      file_centre /= double(roots.size());
      radius = head.semi_axes_m.mean();
    }
    scale = head.semi_axes_m.mean() / radius;
    // Rows: the file's directions that become the rig's X, Y (up) and Z (face).
    const Eigen::Vector3d up = o.file_up.normalized();
    const Eigen::Vector3d front = (o.file_front - o.file_front.dot(up) * up).normalized();
    Eigen::Matrix3d rig_r_file;
    rig_r_file.row(0) = up.cross(front);
    rig_r_file.row(1) = up;
    rig_r_file.row(2) = front;
    rig_from_file = RigidTransform(rig_r_file, head.centre_m);
  }
  for (auto& s : strands) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : s.points) pts.push_back(rig_from_file * (scale * (Eigen::Vector3d(p[0], p[1], p[2]) - file_centre)));
    if (pts.empty()) continue;
    if (!o.rig_from_file) {
      // Snap the root onto the scalp along the head normal, carrying the strand with it.
      Eigen::Vector3d q = (pts[0] - head.centre_m).cwiseQuotient(head.semi_axes_m);
      Eigen::Vector3d on_scalp = head.centre_m + (q.normalized()).cwiseProduct(head.semi_axes_m);
      Eigen::Vector3d shift = on_scalp - pts[0];
      for (auto& p : pts) {
        p += shift;
        PushOutOfHead(head, 0.002, &p);
      }
    }
    model.strands.push_back(ToStrand(pts));
  }
  const int64_t total = int64_t(model.strands.size()) * (1 + int64_t(o.children_per_guide));
  if (total > kMaxStrands)
    return InvalidArgument("hair: " + std::to_string(model.strands.size()) + " guides x (1 + children_per_guide " +
                           std::to_string(o.children_per_guide) + ") = " + std::to_string(total) + " strands, more than the " +
                           std::to_string(kMaxStrands) + " allowed");
  HAIR_RETURN_IF_ERROR(AddChildren(head, o.clumps, int(model.strands.size()) * o.children_per_guide, {}, o.seed, &model));
  return model;
}

}  // namespace hair::sim
