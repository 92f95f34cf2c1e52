#include "server/eval/strand2d_metrics.h"

#include <algorithm>
#include <cmath>

#include "common/core/units.h"
#include "common/geometry/nearest_points.h"

namespace hair::eval {
namespace {

struct Oriented {
  std::vector<Eigen::Vector3f> points;  // z = 0, for the 3D kd-tree
  std::vector<Eigen::Vector2d> tangents;
};

Oriented WithTangents(const std::vector<Polyline2d>& lines) {
  Oriented o;
  for (const auto& l : lines) {
    if (l.size() < 2) continue;
    for (size_t i = 0; i < l.size(); ++i) {
      const Eigen::Vector2d t = l[std::min(i + 1, l.size() - 1)] - l[i == 0 ? 0 : i - 1];
      if (t.norm() <= 0) continue;
      o.points.emplace_back(float(l[i].x()), float(l[i].y()), 0.f);
      o.tangents.push_back(t.normalized());
    }
  }
  return o;
}

// How many of `from` have a point of `to` within radius whose tangent is within the angle.
size_t CountMatched(const Oriented& from, const Oriented& to, const NearestPoints& tree, float radius, double min_abs_cos,
                    std::vector<float>* nearest, std::vector<uint8_t>* flags = nullptr) {
  size_t matched = 0;
  std::vector<uint32_t> idx;
  if (flags) flags->assign(from.points.size(), 0);
  for (size_t i = 0; i < from.points.size(); ++i) {
    if (nearest) {
      uint32_t j;
      float d2;
      if (tree.Nearest(from.points[i], &j, &d2)) nearest->push_back(std::sqrt(d2));
    }
    tree.WithinRadius(from.points[i], radius, &idx);
    for (uint32_t j : idx)
      if (std::abs(from.tangents[i].dot(to.tangents[j])) >= min_abs_cos) {
        ++matched;
        if (flags) (*flags)[i] = 1;
        break;
      }
  }
  return matched;
}

std::vector<Polyline2d> Densify(const std::vector<Polyline2d>& lines, double spacing) {
  std::vector<Polyline2d> out;
  out.reserve(lines.size());
  for (const auto& l : lines) {
    Polyline2d d;
    for (size_t i = 0; i < l.size(); ++i) {
      if (i > 0) {
        const int n = int(std::ceil((l[i] - l[i - 1]).norm() / spacing));
        for (int k = 1; k < n; ++k) d.push_back(l[i - 1] + (l[i] - l[i - 1]) * (double(k) / n));
      }
      d.push_back(l[i]);
    }
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace

Status Strand2dMatchOptions::Validate() const {
  if (!(max_distance_px > 0)) return InvalidArgument("Strand2dMatchOptions.max_distance_px must be > 0, got " + std::to_string(max_distance_px));
  if (!(max_angle_deg >= 0 && max_angle_deg <= 90))
    return InvalidArgument("Strand2dMatchOptions.max_angle_deg must be in 0..90, got " + std::to_string(max_angle_deg));
  if (!(truth_spacing_px > 0 && truth_spacing_px < max_distance_px))
    return InvalidArgument("Strand2dMatchOptions.truth_spacing_px must be in (0, max_distance_px), got " + std::to_string(truth_spacing_px));
  return Status::Ok();
}

Result<Strand2dScore> ScoreStrands2d(const Strand2dMatchOptions& o, const std::vector<Polyline2d>& traced, const std::vector<Polyline2d>& truth,
                                     std::vector<uint8_t>* traced_matched) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Oriented t = WithTangents(traced), g = WithTangents(Densify(truth, o.truth_spacing_px));
  if (g.points.empty()) return InvalidArgument("ScoreStrands2d: no true point to score against (the truth has no polyline of 2 or more points)");
  Strand2dScore s;
  s.points = t.points.size();
  s.truth_points = g.points.size();
  const double min_cos = std::cos(DegToRad(o.max_angle_deg));
  const float r = float(o.max_distance_px);
  const NearestPoints truth_tree(g.points);
  std::vector<float> nearest;
  s.matched = CountMatched(t, g, truth_tree, r, min_cos, &nearest, traced_matched);
  if (!t.points.empty()) {
    const NearestPoints traced_tree(t.points);
    s.truth_matched = CountMatched(g, t, traced_tree, r, min_cos, nullptr);
  }
  s.precision = s.points ? double(s.matched) / double(s.points) : 0;
  s.recall = double(s.truth_matched) / double(s.truth_points);
  if (!nearest.empty()) {
    std::nth_element(nearest.begin(), nearest.begin() + long(nearest.size() / 2), nearest.end());
    s.median_distance_px = nearest[nearest.size() / 2];
  }
  return s;
}

Result<std::vector<Polyline2d>> ProjectVisibleStrands(const std::vector<Strand>& strands, const std::vector<std::string>& visible,
                                                      const std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector3d&)>& project) {
  if (visible.size() != strands.size())
    return InvalidArgument("ProjectVisibleStrands: " + std::to_string(visible.size()) + " visibility strings for " + std::to_string(strands.size()) +
                           " strands");
  std::vector<Polyline2d> out;
  for (size_t i = 0; i < strands.size(); ++i) {
    const auto& pts = strands[i].points;
    if (visible[i].size() != pts.size())
      return InvalidArgument("ProjectVisibleStrands: strand " + std::to_string(i) + " has " + std::to_string(pts.size()) + " points and " +
                             std::to_string(visible[i].size()) + " visibility flags");
    Polyline2d run;
    for (size_t k = 0; k <= pts.size(); ++k) {
      std::optional<Eigen::Vector2d> px;
      if (k < pts.size() && visible[i][k] == '1') px = project(Eigen::Vector3d(pts[k][0], pts[k][1], pts[k][2]));
      if (px) {
        run.push_back(*px);
      } else {
        if (run.size() >= 2) out.push_back(std::move(run));
        run.clear();
      }
    }
  }
  return out;
}

}  // namespace hair::eval
