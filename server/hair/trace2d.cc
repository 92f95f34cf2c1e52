#include "server/hair/trace2d.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <opencv2/imgproc.hpp>

#include "common/core/stopwatch.h"
#include "common/core/units.h"

namespace hair::strands {
namespace {

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

enum class Stop { kMaxLength, kBend, kBorder, kCovered, kLowConfidence };

// The field sampled between pixels: bilinear over the confidence-weighted doubled-angle vectors,
// so that neighbours that disagree lower the confidence instead of averaging to a wrong angle.
class FieldSampler {
 public:
  explicit FieldSampler(const OrientationField& f) : w_(f.width), h_(f.height), vx_(f.angle_rad.size()), vy_(f.angle_rad.size()) {
    for (size_t i = 0; i < vx_.size(); ++i) {
      vx_[i] = f.confidence[i] * std::cos(2 * f.angle_rad[i]);
      vy_[i] = f.confidence[i] * std::sin(2 * f.angle_rad[i]);
    }
  }
  bool Inside(const Vector2d& p) const { return p.x() >= 0 && p.y() >= 0 && p.x() <= w_ - 1 && p.y() <= h_ - 1; }
  // Confidence and unit direction at p (inside), the direction turned to agree with `heading`.
  double At(const Vector2d& p, const Vector2d& heading, Vector2d* dir) const {
    const int x0 = std::min(int(p.x()), w_ - 2 < 0 ? 0 : w_ - 2), y0 = std::min(int(p.y()), h_ - 2 < 0 ? 0 : h_ - 2);
    const int x1 = std::min(x0 + 1, w_ - 1), y1 = std::min(y0 + 1, h_ - 1);
    const double fx = p.x() - x0, fy = p.y() - y0;
    auto lerp = [&](const std::vector<float>& v) {
      const double top = (1 - fx) * v[Idx(x0, y0)] + fx * v[Idx(x1, y0)];
      const double bottom = (1 - fx) * v[Idx(x0, y1)] + fx * v[Idx(x1, y1)];
      return (1 - fy) * top + fy * bottom;
    };
    const double cx = lerp(vx_), cy = lerp(vy_);
    const double a = 0.5 * std::atan2(cy, cx);
    *dir = Vector2d(std::cos(a), std::sin(a));
    if (dir->dot(heading) < 0) *dir = -*dir;
    return std::hypot(cx, cy);
  }

 private:
  size_t Idx(int x, int y) const { return size_t(y) * size_t(w_) + size_t(x); }
  int w_, h_;
  std::vector<float> vx_, vy_;
};

// Which field pixels already carry a strand, and its undirected angle there.
class Coverage {
 public:
  Coverage(int w, int h) : w_(w), h_(h), angle_(size_t(w) * h, std::numeric_limits<float>::quiet_NaN()) {}
  // Whether p lies on a strand within max_angle_rad of `dir`.
  bool Covered(const Vector2d& p, const Vector2d& dir, double max_angle_rad) const {
    const int x = int(std::lround(p.x())), y = int(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= w_ || y >= h_) return false;
    const float a = angle_[size_t(y) * w_ + x];
    if (std::isnan(a)) return false;
    return std::abs(dir.x() * std::cos(a) + dir.y() * std::sin(a)) >= std::cos(max_angle_rad);
  }
  void Stamp(const std::vector<Vector2d>& pts, double radius) {
    const int r = int(std::ceil(radius));
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      const Vector2d d = pts[i + 1] - pts[i];
      const double len = d.norm();
      if (len <= 0) continue;
      double a = std::atan2(d.y(), d.x());
      if (a < 0) a += kPi;
      const int n = std::max(1, int(std::ceil(len / 0.5)));
      for (int k = 0; k <= n; ++k) {
        const Vector2d c = pts[i] + d * (double(k) / n);
        const int cx = int(std::lround(c.x())), cy = int(std::lround(c.y()));
        for (int y = cy - r; y <= cy + r; ++y)
          for (int x = cx - r; x <= cx + r; ++x) {
            if (x < 0 || y < 0 || x >= w_ || y >= h_) continue;
            if ((Vector2d(x, y) - c).squaredNorm() > radius * radius + 1e-9) continue;
            angle_[size_t(y) * w_ + x] = float(a);
          }
      }
    }
  }

 private:
  int w_, h_;
  std::vector<float> angle_;
};

// Everything one trace needs, in field px.
struct Tracer {
  const TraceOptions& o;
  const FieldSampler& field;
  const Coverage& coverage;
  const Mask& mask;
  double scale;  // field px per mask px
  double step, budget, max_length, cos_bend, cover_angle;

  const Mask* inner;  // the mask shrunk by border_margin_px, at the field's level; null when the margin is 0

  bool InMask(const Vector2d& p) const {
    if (!field.Inside(p)) return false;
    if (!o.stop_at_mask_border) return true;
    if (inner) return inner->at(int(std::lround(p.x())), int(std::lround(p.y()))) != 0;
    const int x = int(std::lround((p.x() + 0.5) / scale - 0.5)), y = int(std::lround((p.y() + 0.5) / scale - 0.5));
    if (x < 0 || y < 0 || x >= mask.width || y >= mask.height) return false;
    return mask.at(x, y) != 0;
  }

  // From p0 along `heading`, the points after p0, and why it stopped.
  Stop OneWay(const Vector2d& p0, Vector2d heading, std::vector<Vector2d>* pts, int* occlusions) const {
    Vector2d p = p0, d = heading;
    size_t confident = 0;  // pts[0, confident) end at a point of high confidence
    bool occluded = false;
    double occluded_len = 0;
    int covered_run = 0;
    while (true) {
      if (double(pts->size() + 1) * step > max_length) return Stop::kMaxLength;
      Vector2d q;
      if (!occluded) {
        Vector2d t1, t2;
        field.At(p, d, &t1);
        const Vector2d mid = p + 0.5 * step * t1;
        if (!field.Inside(mid)) {
          pts->resize(confident);
          return Stop::kBorder;
        }
        field.At(mid, t1, &t2);
        if (t2.dot(d) < cos_bend) {
          pts->resize(confident);
          return Stop::kBend;
        }
        q = p + step * t2;
        d = t2;
      } else {
        q = p + step * d;
        occluded_len += step;
        if (occluded_len > budget) {
          pts->resize(confident);
          return Stop::kLowConfidence;
        }
      }
      if (!InMask(q)) {
        pts->resize(confident);
        return Stop::kBorder;
      }
      Vector2d tq;
      const double cq = field.At(q, d, &tq);
      pts->push_back(q);
      p = q;
      if (!occluded && cq < o.low_confidence) {
        occluded = true;
        occluded_len = 0;
      } else if (occluded && cq >= o.high_confidence && tq.dot(d) >= cos_bend) {
        occluded = false;
        ++*occlusions;
      }
      if (!occluded && cq >= o.high_confidence) confident = pts->size();
      if (coverage.Covered(q, d, cover_angle)) {
        if (++covered_run > o.max_covered_steps) {
          pts->resize(std::min(confident, pts->size() - size_t(covered_run)));
          return Stop::kCovered;
        }
      } else {
        covered_run = 0;
      }
    }
  }
};

double Length(const std::vector<Vector2d>& pts) {
  double l = 0;
  for (size_t i = 1; i < pts.size(); ++i) l += (pts[i] - pts[i - 1]).norm();
  return l;
}

// A point every `spacing` along the polyline, both ends kept (spacing 0: all of them).
std::vector<Vector2d> Resample(const std::vector<Vector2d>& pts, double spacing) {
  if (spacing <= 0 || pts.size() < 2) return pts;
  std::vector<Vector2d> out{pts.front()};
  double next = spacing, along = 0;
  for (size_t i = 1; i < pts.size(); ++i) {
    const double seg = (pts[i] - pts[i - 1]).norm();
    while (seg > 0 && next <= along + seg) {
      out.push_back(pts[i - 1] + (pts[i] - pts[i - 1]) * ((next - along) / seg));
      next += spacing;
    }
    along += seg;
  }
  if ((out.back() - pts.back()).norm() > 1e-6 * std::max(1.0, spacing)) {
    if ((out.back() - pts.back()).norm() < 0.5 * spacing && out.size() > 1)
      out.back() = pts.back();
    else
      out.push_back(pts.back());
  }
  return out;
}

}  // namespace

Status TraceOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& want, double got) {
    return InvalidArgument("TraceOptions." + field + " must be " + want + ", got " + std::to_string(got));
  };
  if (!(seed_min_confidence >= 0 && seed_min_confidence <= 1)) return bad("seed_min_confidence", "in 0..1", seed_min_confidence);
  if (!(seed_spacing_px > 0)) return bad("seed_spacing_px", "> 0", seed_spacing_px);
  if (!(ridge_halfwidth_px >= 0)) return bad("ridge_halfwidth_px", ">= 0", ridge_halfwidth_px);
  if (!(step_px >= 0.25 && step_px <= 20)) return bad("step_px", "in 0.25..20", step_px);
  if (!(max_bend_deg > 0 && max_bend_deg <= 90)) return bad("max_bend_deg", "in (0, 90]", max_bend_deg);
  if (!(low_confidence >= 0 && low_confidence <= 1)) return bad("low_confidence", "in 0..1", low_confidence);
  if (!(high_confidence >= low_confidence && high_confidence <= 1)) return bad("high_confidence", "in low_confidence..1", high_confidence);
  if (!(occlusion_budget_px >= 0)) return bad("occlusion_budget_px", ">= 0", occlusion_budget_px);
  if (!(min_length_px >= 0)) return bad("min_length_px", ">= 0", min_length_px);
  if (!(max_length_px > min_length_px)) return bad("max_length_px", "> min_length_px", max_length_px);
  if (!(border_margin_px >= 0)) return bad("border_margin_px", ">= 0", border_margin_px);
  if (!(coverage_radius_px >= 0)) return bad("coverage_radius_px", ">= 0", coverage_radius_px);
  if (!(coverage_max_angle_deg >= 0 && coverage_max_angle_deg <= 90)) return bad("coverage_max_angle_deg", "in 0..90", coverage_max_angle_deg);
  if (max_covered_steps < 0) return bad("max_covered_steps", ">= 0", max_covered_steps);
  if (max_strands < 1) return bad("max_strands", ">= 1", max_strands);
  if (!(output_spacing_px >= 0)) return bad("output_spacing_px", ">= 0", output_spacing_px);
  return Status::Ok();
}

Result<TraceResult> TraceStrands(const TraceOptions& o, const OrientationField& field, const Mask& mask, const TraceHints& hints) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const size_t n = size_t(field.width) * size_t(field.height);
  if (field.width < 2 || field.height < 2 || field.angle_rad.size() != n || field.confidence.size() != n)
    return InvalidArgument("TraceStrands: the field is " + std::to_string(field.width) + "x" + std::to_string(field.height) +
                           " with arrays that do not match it; expected at least 2x2");
  if (mask.empty() || mask.data.size() != size_t(mask.width) * mask.height)
    return InvalidArgument("TraceStrands: the mask is empty or its data does not match its size");
  const double scale = double(field.width) / mask.width;
  if (scale > 1 + 1e-9 || std::abs(mask.height * scale - field.height) > 1.0)
    return InvalidArgument("TraceStrands: the field (" + std::to_string(field.width) + "x" + std::to_string(field.height) +
                           ") is not a level of the mask's image (" + std::to_string(mask.width) + "x" + std::to_string(mask.height) + ")");
  const Stopwatch watch;
  TraceResult out;
  auto& s = out.summary;

  // The mask's bounding box, for the seed search and the default root point.
  int bx0 = mask.width, by0 = mask.height, bx1 = -1, by1 = -1;
  for (int y = 0; y < mask.height; ++y) {
    const uint8_t* row = &mask.data[size_t(y) * mask.width];
    for (int x = 0; x < mask.width; ++x)
      if (row[x]) bx0 = std::min(bx0, x), bx1 = std::max(bx1, x), by0 = std::min(by0, y), by1 = std::max(by1, y);
  }
  if (bx1 < 0) {
    s.termination = Termination::kFailed;
    s.message = "the mask has no pixel set";
    s.time_s = watch.ElapsedS();
    return out;
  }
  const Vector2d root_target = hints.scalp_centre_px.value_or(Vector2d(0.5 * (bx0 + bx1), by0));

  const FieldSampler sampler(field);
  Coverage coverage(field.width, field.height);
  Tracer tracer{o,
                sampler,
                coverage,
                mask,
                scale,
                o.step_px * scale,
                o.occlusion_budget_px * scale,
                o.max_length_px * scale,
                std::cos(DegToRad(o.max_bend_deg)),
                DegToRad(o.coverage_max_angle_deg),
                nullptr};
  Mask inner;
  if (o.stop_at_mask_border && o.border_margin_px > 0) {
    inner = Mask(field.width, field.height);
    for (int y = 0; y < field.height; ++y)
      for (int x = 0; x < field.width; ++x) {
        const int mx = std::clamp(int(std::lround((x + 0.5) / scale - 0.5)), 0, mask.width - 1);
        const int my = std::clamp(int(std::lround((y + 0.5) / scale - 0.5)), 0, mask.height - 1);
        inner.at(x, y) = mask.at(mx, my) ? 255 : 0;
      }
    try {
      const int r = std::max(1, int(std::lround(o.border_margin_px * scale)));
      cv::Mat m(inner.height, inner.width, CV_8U, inner.data.data());
      cv::erode(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
                cv::Scalar(0));
    } catch (const cv::Exception& e) {
      return Internal(std::string("TraceStrands: OpenCV: ") + e.what());
    }
    tracer.inner = &inner;
  }

  // Seeds: the most confident ridge pixel of each cell.
  struct Seed {
    float conf;
    int x, y;
  };
  std::vector<Seed> seeds;
  {
    const double cell = std::max(1.0, o.seed_spacing_px * scale);
    const int ridge_reach = std::max(1, int(std::lround(o.ridge_halfwidth_px * scale)));
    const int fx0 = std::max(0, int(bx0 * scale) - 1), fy0 = std::max(0, int(by0 * scale) - 1);
    const int fx1 = std::min(field.width - 1, int(std::ceil(bx1 * scale)) + 1), fy1 = std::min(field.height - 1, int(std::ceil(by1 * scale)) + 1);
    const int cw = int(std::ceil((fx1 - fx0 + 1) / cell)), ch = int(std::ceil((fy1 - fy0 + 1) / cell));
    std::vector<Seed> best(size_t(cw) * ch, Seed{-1.f, 0, 0});
    for (int y = std::max(1, fy0); y <= std::min(fy1, field.height - 2); ++y)
      for (int x = std::max(1, fx0); x <= std::min(fx1, field.width - 2); ++x) {
        const float c = field.conf(x, y);
        if (c < o.seed_min_confidence) continue;
        const float a = field.angle(x, y);
        const Vector2d nrm(-std::sin(a), std::cos(a));
        bool ridge = true;
        for (int k = 1; k <= ridge_reach && ridge; ++k)
          for (int side : {-1, 1}) {
            const int qx = x + int(std::lround(side * k * nrm.x())), qy = y + int(std::lround(side * k * nrm.y()));
            if (qx >= 0 && qy >= 0 && qx < field.width && qy < field.height && field.conf(qx, qy) > c) ridge = false;
          }
        if (!ridge) continue;
        if (!tracer.InMask(Vector2d(x, y))) continue;
        Seed& b = best[size_t(int((y - fy0) / cell)) * cw + size_t(int((x - fx0) / cell))];
        if (c > b.conf) b = {c, x, y};
      }
    for (const Seed& b : best)
      if (b.conf >= 0) seeds.push_back(b);
    std::stable_sort(seeds.begin(), seeds.end(), [](const Seed& a, const Seed& b) { return a.conf > b.conf; });
  }
  s.seeds = int(seeds.size());

  const double cover_radius = o.coverage_radius_px * scale;
  for (const Seed& seed : seeds) {
    if (int(out.strands.size()) >= o.max_strands) break;
    const Vector2d p0(seed.x, seed.y);
    const double a = field.angle(seed.x, seed.y);
    const Vector2d d0(std::cos(a), std::sin(a));
    if (coverage.Covered(p0, d0, tracer.cover_angle)) continue;
    ++s.seeds_traced;
    std::vector<Vector2d> fwd, bwd;
    const Stop sf = tracer.OneWay(p0, d0, &fwd, &s.occlusions_crossed);
    const Stop sb = tracer.OneWay(p0, -d0, &bwd, &s.occlusions_crossed);
    std::vector<Vector2d> pts(bwd.rbegin(), bwd.rend());
    pts.push_back(p0);
    pts.insert(pts.end(), fwd.begin(), fwd.end());
    for (Vector2d& p : pts) p = (p.array() + 0.5) / scale - 0.5;
    const double length = Length(pts);
    if (length < o.min_length_px || pts.size() < 2) {
      ++s.dropped_short;
      continue;
    }
    for (Stop st : {sf, sb}) {
      s.stopped_bend += st == Stop::kBend;
      s.stopped_mask += st == Stop::kBorder;
      s.stopped_covered += st == Stop::kCovered;
      s.stopped_low_confidence += st == Stop::kLowConfidence;
    }
    {
      std::vector<Vector2d> field_pts(bwd.rbegin(), bwd.rend());
      field_pts.push_back(p0);
      field_pts.insert(field_pts.end(), fwd.begin(), fwd.end());
      coverage.Stamp(field_pts, cover_radius);
    }
    if ((pts.back() - root_target).squaredNorm() < (pts.front() - root_target).squaredNorm()) std::reverse(pts.begin(), pts.end());
    Strand2d strand;
    strand.points = Resample(pts, o.output_spacing_px);
    s.total_length_px += length;
    s.points += strand.points.size();
    out.strands.push_back(std::move(strand));
  }
  s.strands = int(out.strands.size());
  s.mean_length_px = s.strands ? s.total_length_px / s.strands : 0;
  s.termination = s.strands ? Termination::kConverged : Termination::kNoConvergence;
  s.message = std::to_string(s.strands) + " strands from " + std::to_string(s.seeds_traced) + " of " + std::to_string(s.seeds) + " seeds, " +
              std::to_string(s.dropped_short) + " too short";
  s.time_s = watch.ElapsedS();
  return out;
}

}  // namespace hair::strands
