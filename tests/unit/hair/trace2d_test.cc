#include "server/hair/trace2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "server/hair/orientation.h"

namespace hair::strands {
namespace {

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

// Hanging wavy curves x = x0 + 12 sin(2 pi y / 160) for y in [y0, y1], sampled every 0.25 px.
struct Curves {
  std::vector<std::vector<Vector2d>> lines;
  void Add(double x0, double y0, double y1) {
    std::vector<Vector2d> l;
    for (double y = y0; y <= y1; y += 0.25) l.emplace_back(x0 + 12 * std::sin(2 * kPi * y / 160), y);
    lines.push_back(std::move(l));
  }
  // Distance from p to the nearest curve point, that point's unit tangent and its curve.
  double Nearest(const Vector2d& p, Vector2d* tangent, int* curve) const {
    double best = 1e18;
    for (size_t c = 0; c < lines.size(); ++c)
      for (size_t i = 0; i + 1 < lines[c].size(); ++i) {
        const double d = (lines[c][i] - p).squaredNorm();
        if (d < best) best = d, *tangent = (lines[c][i + 1] - lines[c][i]).normalized(), *curve = int(c);
      }
    return std::sqrt(best);
  }
};

// The field the curves would give: near a curve (within 2 px) its tangent, with a confidence that
// peaks on the curve (1) and falls to 0.2 at 2 px, as a filter's does across a strand; else 0.
OrientationField FieldOf(const Curves& curves, int w, int h) {
  OrientationField f;
  f.width = w;
  f.height = h;
  f.angle_rad.assign(size_t(w) * h, 0.f);
  f.confidence.assign(size_t(w) * h, 0.f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      Vector2d t = Vector2d::Zero();
      int c = -1;
      const double d = curves.Nearest(Vector2d(x, y), &t, &c);
      if (d > 2.0) continue;
      double a = std::atan2(t.y(), t.x());
      if (a < 0) a += kPi;
      if (a >= kPi) a -= kPi;
      f.angle_rad[size_t(y) * w + x] = float(a);
      f.confidence[size_t(y) * w + x] = float(1 - 0.4 * d);
    }
  return f;
}

// Every traced point lies within max_px of a drawn curve and runs along it, and each strand
// stays with one curve.
void ExpectOnCurves(const TraceResult& r, const Curves& curves, double max_px) {
  for (size_t s = 0; s < r.strands.size(); ++s) {
    const auto& pts = r.strands[s].points;
    int first_curve = -1;
    for (size_t i = 0; i < pts.size(); ++i) {
      Vector2d t = Vector2d::Zero();
      int c = -1;
      const double d = curves.Nearest(pts[i], &t, &c);
      EXPECT_LT(d, max_px) << "strand " << s << " point " << i << " (" << pts[i].transpose() << ")";
      if (first_curve < 0) first_curve = c;
      EXPECT_EQ(c, first_curve) << "strand " << s << " jumps curves at point " << i;
      if (i + 1 < pts.size()) {
        const Vector2d step = (pts[i + 1] - pts[i]).normalized();
        EXPECT_GT(std::abs(step.dot(t)), std::cos(15 * kPi / 180)) << "strand " << s << " point " << i << " crosses its curve";
      }
    }
  }
}

TEST(TraceOptions, DefaultsAreValid) { EXPECT_TRUE(TraceOptions{}.Validate().ok()); }

TEST(TraceOptions, ValidateNamesTheField) {
  TraceOptions o;
  o.step_px = 0;
  EXPECT_NE(o.Validate().message().find("step_px"), std::string::npos) << o.Validate().message();
  o = {};
  o.high_confidence = 0.01;  // below low_confidence
  EXPECT_NE(o.Validate().message().find("high_confidence"), std::string::npos);
  o = {};
  o.max_length_px = 10;  // below min_length_px
  EXPECT_NE(o.Validate().message().find("max_length_px"), std::string::npos);
  o = {};
  o.max_bend_deg = 120;
  EXPECT_NE(o.Validate().message().find("max_bend_deg"), std::string::npos);
}

TEST(TraceStrands, RefusesAFieldThatIsNotALevelOfTheMask) {
  Curves c;
  c.Add(50, 10, 90);
  const OrientationField f = FieldOf(c, 100, 100);
  EXPECT_FALSE(TraceStrands({}, f, Mask(100, 300, 255), {}).ok());
  EXPECT_FALSE(TraceStrands({}, f, Mask(), {}).ok());
}

TEST(TraceStrands, FollowsDrawnCurvesFromTheRootNearerTheHint) {
  const int w = 300, h = 400;
  Curves curves;
  for (double x0 : {50.0, 100.0, 150.0, 200.0, 250.0}) curves.Add(x0, 40, 360);
  const OrientationField f = FieldOf(curves, w, h);
  TraceOptions o;
  o.seed_min_confidence = 0.5;
  TraceHints top;
  top.scalp_centre_px = Vector2d(150, -100);
  auto r = TraceStrands(o, f, Mask(w, h, 255), top);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // One strand per curve: the coverage map stops the other seeds along it.
  EXPECT_EQ(r->strands.size(), 5u) << r->summary.message;
  ExpectOnCurves(*r, curves, 2.5);
  for (const auto& s : r->strands) {
    ASSERT_GE(s.points.size(), 2u);
    EXPECT_LT(s.points.front().y(), s.points.back().y()) << "the root is the end nearer the hint";
    // Each curve is 320 px tall, about 350 px long; the strand runs to within a few steps of its ends.
    EXPECT_LT(s.points.front().y(), 50);
    EXPECT_GT(s.points.back().y(), 350);
  }
  EXPECT_NEAR(r->summary.mean_length_px, 350, 15);

  // With the hint below, every root is at the bottom.
  TraceHints bottom;
  bottom.scalp_centre_px = Vector2d(150, 800);
  auto rb = TraceStrands(o, f, Mask(w, h, 255), bottom);
  ASSERT_TRUE(rb.ok());
  for (const auto& s : rb->strands) EXPECT_GT(s.points.front().y(), s.points.back().y());
  // Without a hint the root is the end nearer the top of the mask.
  auto rn = TraceStrands(o, f, Mask(w, h, 255), {});
  ASSERT_TRUE(rn.ok());
  for (const auto& s : rn->strands) EXPECT_LT(s.points.front().y(), s.points.back().y());
}

TEST(TraceStrands, StaysInsideTheMaskAndDropsShortStrands) {
  const int w = 300, h = 400;
  Curves curves;
  curves.Add(60, 40, 360);
  curves.Add(150, 40, 360);
  curves.Add(240, 100, 125);  // about 26 px long
  const OrientationField f = FieldOf(curves, w, h);
  Mask mask(w, h, 0);
  for (int y = 0; y < 250; ++y)
    for (int x = 0; x < w; ++x) mask.at(x, y) = 255;
  TraceOptions o;
  o.min_length_px = 40;
  auto r = TraceStrands(o, f, mask, {});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 2u) << r->summary.message;
  ExpectOnCurves(*r, curves, 2.5);
  for (const auto& s : r->strands) {
    for (const auto& p : s.points) EXPECT_LT(p.y(), 250.5) << "outside the mask";
    EXPECT_GT(s.points.back().y(), 240) << "it runs to the mask's border";
    EXPECT_GT(s.points.front().x(), 30);
    EXPECT_LT(s.points.front().x(), 200) << "no strand on the short curve";
  }
  EXPECT_GE(r->summary.dropped_short, 1);
  EXPECT_GE(r->summary.stopped_mask, 2);
  // With a margin the strands stop that far inside the border.
  TraceOptions margin = o;
  margin.border_margin_px = 10;
  auto inner = TraceStrands(margin, f, mask, {});
  ASSERT_TRUE(inner.ok());
  ASSERT_EQ(inner->strands.size(), 2u);
  for (const auto& s : inner->strands) {
    for (const auto& p : s.points) EXPECT_LT(p.y(), 240.5) << "within 10 px of the mask's border";
    EXPECT_GT(s.points.back().y(), 230);
  }
  // With a lower minimum the short curve yields a strand too.
  o.min_length_px = 10;
  auto all = TraceStrands(o, f, mask, {});
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->strands.size(), 3u);
}

// A gap of 8 px with no confidence across a curve: crossed within the occlusion budget, not past it.
TEST(TraceStrands, CrossesShortOcclusionsWithinItsBudget) {
  const int w = 200, h = 400;
  Curves curves;
  curves.Add(100, 40, 360);
  OrientationField f = FieldOf(curves, w, h);
  for (int y = 196; y < 204; ++y)
    for (int x = 0; x < w; ++x) f.confidence[size_t(y) * w + x] = 0.f;
  TraceOptions o;
  o.occlusion_budget_px = 12;
  auto r = TraceStrands(o, f, Mask(w, h, 255), {});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_LT(r->strands[0].points.front().y(), 50);
  EXPECT_GT(r->strands[0].points.back().y(), 350);
  EXPECT_GE(r->summary.occlusions_crossed, 1);
  o.occlusion_budget_px = 4;
  auto cut = TraceStrands(o, f, Mask(w, h, 255), {});
  ASSERT_TRUE(cut.ok());
  EXPECT_EQ(cut->strands.size(), 2u) << "the gap splits the curve in two";
  for (const auto& s : cut->strands)
    for (const auto& p : s.points) EXPECT_FALSE(p.y() > 197 && p.y() < 203) << "no point inside the gap";
}

// End to end on a drawn photo: dark wavy lines on a light ground, the field at half resolution.
TEST(TraceStrands, TracesLinesDrawnInAPhoto) {
  const int w = 400, h = 480;
  Curves curves;
  for (double x0 = 60; x0 <= 340; x0 += 20) curves.Add(x0, 40, 440);
  ColorImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      // Lines 4 px wide with soft edges: the curve's x at this row is exact.
      double d = 1e9;
      for (const auto& l : curves.lines) {
        if (y < l.front().y() || y > l.back().y()) continue;
        d = std::min(d, std::abs(x - (l.front().x() - 12 * std::sin(2 * kPi * l.front().y() / 160) + 12 * std::sin(2 * kPi * y / 160))));
      }
      const double g = 200 - 120 * std::clamp(2.5 - d, 0.0, 1.0);
      for (int c = 0; c < 3; ++c) img.rgb[(size_t(y) * w + x) * 3 + c] = uint8_t(g);
    }
  Mask mask(w, h, 0);
  for (int y = 20; y < 460; ++y)
    for (int x = 30; x < 370; ++x) mask.at(x, y) = 255;
  OrientationOptions oo;
  oo.working_width_px = w / 2;
  auto field = ComputeOrientationField(oo, img, mask);
  ASSERT_TRUE(field.ok()) << field.status().ToString();
  TraceHints hint;
  hint.scalp_centre_px = Vector2d(200, 0);
  auto r = TraceStrands({}, field->field, mask, hint);
  ASSERT_TRUE(r.ok());
  ASSERT_GE(r->strands.size(), 10u) << r->summary.message;
  // Half-resolution filtering and tracing: within 5 full-resolution px of a line, along it (the
  // filters' support carries the field a few px past a line's ends).
  ExpectOnCurves(*r, curves, 5.0);
  double total = 0;
  for (const auto& s : r->strands) {
    EXPECT_LT(s.points.front().y(), s.points.back().y());
    for (size_t i = 1; i < s.points.size(); ++i) total += (s.points[i] - s.points[i - 1]).norm();
  }
  // 15 lines of ~420 px: most of their length is traced.
  EXPECT_GT(total, 0.7 * 15 * 420);
}

}  // namespace
}  // namespace hair::strands
