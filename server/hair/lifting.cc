// Stage 5, lifting (thesis §4.3.1, §6.2.1): 2D strands to 3D through the DSLR point map, with a
// depth fit along each piece, and ThinCloud for Table 6. The map itself is in hair_points.cc.
#include "server/hair/lifting.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/core/stopwatch.h"

namespace hair::strands {

// ---- lifting ----

Status LiftOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(map.Validate());
  if (!(sample_step_px == 0 || (sample_step_px >= 0.5 && sample_step_px <= 50)))
    return InvalidArgument("LiftOptions.sample_step_px " + std::to_string(sample_step_px) + ": expected 0 or 0.5..50");
  if (!(surface_window_px >= 0)) return InvalidArgument("LiftOptions.surface_window_px must be >= 0 (0 = the splat radius)");
  if (!(fallback_radius_px >= 0)) return InvalidArgument("LiftOptions.fallback_radius_px must be >= 0 (0 = no nearby search)");
  if (!(surface_window_factor >= 0.1 && surface_window_factor <= 4)) return InvalidArgument("LiftOptions.surface_window_factor: expected 0.1..4");
  if (!(ring_step_px > 0)) return InvalidArgument("LiftOptions.ring_step_px must be > 0");
  if (!(layer_band_m >= 0)) return InvalidArgument("LiftOptions.layer_band_m must be >= 0 (0 = every candidate)");
  if (!(max_depth_jump_m > 0)) return InvalidArgument("LiftOptions.max_depth_jump_m must be > 0");
  if (!(reference_window_px > 0)) return InvalidArgument("LiftOptions.reference_window_px must be > 0");
  if (!(split_depth_jump_m > 0)) return InvalidArgument("LiftOptions.split_depth_jump_m must be > 0");
  if (!(depth_fit_half_window_m == 0 || (depth_fit_half_window_m >= 0.0005 && depth_fit_half_window_m <= 0.05)))
    return InvalidArgument("LiftOptions.depth_fit_half_window_m " + std::to_string(depth_fit_half_window_m) + ": expected 0 or 0.0005..0.05 m");
  if (!(fallback_fit_weight >= 0 && fallback_fit_weight <= 1)) return InvalidArgument("LiftOptions.fallback_fit_weight: expected 0..1");
  if (!(max_gap_px >= 0)) return InvalidArgument("LiftOptions.max_gap_px must be >= 0");
  if (min_points < 1) return InvalidArgument("LiftOptions.min_points must be >= 1");
  return Status::Ok();
}

std::string LiftSummary::BriefReport() const {
  std::ostringstream s;
  s << StageSummary::BriefReport() << ": station " << station_id << ", 2D " << strands_2d << "/" << points_2d << " -> 3D " << strands_3d << "/"
    << points_3d << " (strands/points), " << lifted_fallback << " of " << (lifted_direct + lifted_fallback) << " lifted points by the nearby search, "
    << dropped_no_surface << " samples with no surface, " << strands_split << " strands split, " << strands_lost << " lost";
  return s.str();
}

namespace {

struct Sample {
  Eigen::Vector2d pixel;
  float index = 0;  // fractional control-point index
  double arc = 0;   // arc length from the strand's start, px
  bool lifted = false, fallback = false;
  Eigen::Vector3d p_dslr = Eigen::Vector3d::Zero();
};

std::vector<Sample> Resample(const Strand2d& s, double step) {
  std::vector<Sample> out;
  const auto& p = s.points;
  if (p.empty()) return out;
  double arc = 0;
  out.push_back({p[0], 0.f, 0.0});
  double next = step;
  for (size_t i = 1; i < p.size(); ++i) {
    const double len = (p[i] - p[i - 1]).norm();
    if (step > 0) {
      while (next < arc + len) {
        const double f = (next - arc) / len;
        out.push_back({p[i - 1] + f * (p[i] - p[i - 1]), float(i - 1 + f), next});
        next += step;
      }
    }
    arc += len;
    if (step == 0 || i + 1 == p.size()) {
      if (step > 0 && arc - out.back().arc < 1e-6) continue;
      out.push_back({p[i], float(i), arc});
    }
  }
  return out;
}

// kProjective: where the DSLR ray meets the surface the candidates span: the plane through them
// (least squares) when they span one the ray is not grazing, else their depth weighted by
// closeness to the pixel. DSLR frame.
Eigen::Vector3d SurfaceOnRay(const DslrPointMap& map, const Eigen::Vector2d& pixel, const std::vector<uint32_t>& cand, double tolerance_m) {
  const Eigen::Vector3d ray = map.Ray(pixel);
  double zmin = 1e30, zmax = -1e30;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (uint32_t i : cand) {
    const Eigen::Vector3d p = map.point_dslr(i).cast<double>();
    c += p;
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  c /= double(cand.size());
  if (cand.size() >= 3) {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (uint32_t i : cand) {
      const Eigen::Vector3d d = map.point_dslr(i).cast<double>() - c;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / double(cand.size()));
    const Eigen::Vector3d normal = eig.eigenvectors().col(0);
    const double spread2 = eig.eigenvalues()(1);  // the candidates must span two directions
    const double cosine = normal.dot(ray);
    if (spread2 > 1e-8 && std::abs(cosine) > 0.2) {
      const double t = normal.dot(c) / cosine;
      const Eigen::Vector3d p = ray * t;
      if (p.z() >= zmin - tolerance_m && p.z() <= zmax + tolerance_m) return p;
    }
  }
  double wz = 0, w = 0;
  for (uint32_t i : cand) {
    const double wi = 1.0 / (1.0 + (map.pixel(i).cast<double>() - pixel).norm());
    wz += wi * map.point_dslr(i).z();
    w += wi;
  }
  return ray * ((wz / w) / ray.z());
}

// The thesis's choice: the candidate nearest the pixel, the cloud point itself.
Eigen::Vector3d NearestCandidate(const DslrPointMap& map, const Eigen::Vector2d& pixel, const std::vector<uint32_t>& cand) {
  uint32_t best = cand[0];
  float best_d = 1e30f;
  for (uint32_t i : cand) {
    const float d = (map.pixel(i) - pixel.cast<float>()).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return map.point_dslr(best).cast<double>();
}

// The 3D point of a pixel from its candidates: the thesis's mapping takes the nearest point;
// kProjective applies the surface estimate. (Keeping only the front-most layer of the candidates
// was tried and lifted the simulator's true strand points worse: stray points lie in front.)
Eigen::Vector3d Estimate(const LiftOptions& o, const DslrPointMap& map, const Eigen::Vector2d& pixel, std::vector<uint32_t>* cand) {
  if (map.options().mapping == DslrMapping::kThesis640) return NearestCandidate(map, pixel, *cand);
  if (o.layer_band_m > 0) {
    const double anchor = NearestCandidate(map, pixel, *cand).z();
    cand->erase(std::remove_if(cand->begin(), cand->end(), [&](uint32_t i) { return std::abs(map.point_dslr(i).z() - anchor) > o.layer_band_m; }),
                cand->end());
  }
  switch (o.surface) {
    case SurfaceEstimate::kPlane: return SurfaceOnRay(map, pixel, *cand, map.options().visibility_tolerance_m);
    case SurfaceEstimate::kNearestPoint: return NearestCandidate(map, pixel, *cand);
    case SurfaceEstimate::kMedianDepth: break;
  }
  std::vector<float> z;
  for (uint32_t i : *cand) z.push_back(map.point_dslr(i).z());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  const Eigen::Vector3d ray = map.Ray(pixel);
  return ray * (double(z[z.size() / 2]) / ray.z());
}

// The depths z (DSLR frame) of one piece's samples, at arc lengths s (metres), regularised as
// LiftOptions.depth_fit_half_window_m says: per sample a weighted least-squares quadratic in the arc
// length over the samples within h of it (tricube weights times the prior weights w), twice
// reweighted by Tukey's bisquare on the residuals of the previous pass (scale: 1.4826 times their
// median absolute value over the piece, at least 0.3 mm). Pieces of fewer than 3 samples are left.
std::vector<double> FitDepthAlongPiece(const std::vector<double>& s, const std::vector<double>& z, const std::vector<double>& w, double h) {
  const size_t n = z.size();
  if (n < 3 || h <= 0) return z;
  std::vector<double> fit = z, robust(n, 1.0), resid(n);
  for (int pass = 0; pass < 3; ++pass) {
    if (pass > 0) {
      for (size_t i = 0; i < n; ++i) resid[i] = std::abs(z[i] - fit[i]);
      std::vector<double> r = resid;
      std::nth_element(r.begin(), r.begin() + n / 2, r.end());
      const double scale = std::max(1.4826 * r[n / 2], 0.0003), c = 4.685 * scale;
      for (size_t i = 0; i < n; ++i) {
        const double u = resid[i] / c;
        robust[i] = u < 1 ? (1 - u * u) * (1 - u * u) : 0;
      }
    }
    std::vector<double> next(n);
    size_t lo = 0, hi = 0;
    for (size_t i = 0; i < n; ++i) {
      while (s[i] - s[lo] > h) ++lo;
      while (hi + 1 < n && s[hi + 1] - s[i] <= h) ++hi;
      // Normal equations of z ~ a + b t + c t^2, t = (s_j - s_i) / h.
      Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
      Eigen::Vector3d atz = Eigen::Vector3d::Zero();
      double wsum = 0, wz = 0;
      int used = 0;
      for (size_t j = lo; j <= hi; ++j) {
        const double t = (s[j] - s[i]) / h, a = 1 - std::abs(t * t * t);
        const double wj = a * a * a * w[j] * robust[j];
        if (wj <= 0) continue;
        const Eigen::Vector3d row(1, t, t * t);
        ata += wj * row * row.transpose();
        atz += wj * z[j] * row;
        wsum += wj;
        wz += wj * z[j];
        ++used;
      }
      if (wsum <= 0) {
        next[i] = fit[i];
        continue;
      }
      next[i] = wz / wsum;
      if (used >= 3) {
        Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
        if (ldlt.info() == Eigen::Success && ldlt.isPositive() && std::abs(ldlt.vectorD().minCoeff()) > 1e-9 * wsum) {
          const Eigen::Vector3d coef = ldlt.solve(atz);
          // A quadratic is trusted only near the window's weighted mean depth (1 cm).
          if (coef.allFinite() && std::abs(coef(0) - next[i]) < 0.01) next[i] = coef(0);
        }
      }
    }
    fit = std::move(next);
  }
  return fit;
}

}  // namespace

Result<LiftResult> LiftStrands(const LiftOptions& o, const StationCalibration& station, const std::vector<Eigen::Vector3f>& cloud_rig,
                               const std::vector<Strand2d>& strands) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_ASSIGN_OR_RETURN(DslrPointMap map, DslrPointMap::Build(o.map, station, cloud_rig));
  HAIR_ASSIGN_OR_RETURN(LiftResult r, LiftStrands(o, map, station.station_id, strands));
  r.summary.time_s = watch.ElapsedS();
  return r;
}

Result<LiftResult> LiftStrands(const LiftOptions& o, const DslrPointMap& map, int station_id, const std::vector<Strand2d>& strands) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  for (size_t s = 0; s < strands.size(); ++s)
    for (size_t i = 0; i < strands[s].points.size(); ++i)
      if (!strands[s].points[i].allFinite())
        return InvalidArgument("LiftStrands: station " + std::to_string(station_id) + ", strand " + std::to_string(s) + ", point " +
                               std::to_string(i) + ": not a finite pixel");
  const bool thesis = map.options().mapping == DslrMapping::kThesis640;
  const double window = o.surface_window_px > 0 ? o.surface_window_px : std::max(1.0, o.surface_window_factor * map.splat_radius_px());
  LiftResult r;
  LiftSummary& sum = r.summary;
  sum.station_id = station_id;
  sum.cloud_points = map.size();
  sum.visible_points = map.visible_count();
  sum.strands_2d = strands.size();
  std::vector<uint32_t> cand, keep;
  for (size_t s = 0; s < strands.size(); ++s) {
    sum.points_2d += strands[s].points.size();
    std::vector<Sample> samples = Resample(strands[s], o.sample_step_px);
    sum.samples_2d += samples.size();
    // Direct lifts.
    for (Sample& q : samples) {
      cand.clear();
      if (thesis) {
        const int cx = int(std::floor((q.pixel.x() + 0.5) / map.cell_width_px())), cy = int(std::floor((q.pixel.y() + 0.5) / map.cell_height_px()));
        map.VisibleInCell(cx, cy, &cand);
      } else {
        map.VisibleNear(q.pixel, window, &cand);
      }
      if (cand.empty()) continue;
      q.p_dslr = Estimate(o, map, q.pixel, &cand);
      q.lifted = true;
      ++sum.lifted_direct;
    }
    // The nearby search (§6.2.1), against the depth of the strand's nearest direct lift.
    if (o.fallback_radius_px > 0) {
      // The reference: the nearer of the next direct lift ahead and the last lift behind (a
      // fallback's too, so a run into a hole carries its surface's depth along).
      std::vector<size_t> direct;
      for (size_t i = 0; i < samples.size(); ++i)
        if (samples[i].lifted) direct.push_back(i);
      std::optional<size_t> behind;
      for (size_t i = 0; i < samples.size(); ++i) {
        Sample& q = samples[i];
        if (q.lifted) {
          behind = i;
          continue;
        }
        // With no lift near it on the strand, the reference (if allowed) is the front-most
        // surface within the whole radius: hair is in front of what shows through its holes.
        std::optional<double> ref;
        double best = o.reference_window_px;
        auto it = std::lower_bound(direct.begin(), direct.end(), i);
        if (it != direct.end() && samples[*it].arc - q.arc <= best) {
          best = samples[*it].arc - q.arc;
          ref = samples[*it].p_dslr.z();
        }
        if (behind && q.arc - samples[*behind].arc <= best) ref = samples[*behind].p_dslr.z();
        if (!ref && !o.fallback_without_reference) continue;
        if (!ref) {
          cand.clear();
          map.VisibleNear(q.pixel, o.fallback_radius_px, &cand);
          if (cand.empty()) continue;
          double front = 1e30;
          for (uint32_t c : cand) front = std::min<double>(front, map.point_dslr(c).z());
          ref = front;
        }
        const double start = thesis ? o.ring_step_px : window + o.ring_step_px;
        for (double radius = start;; radius += o.ring_step_px) {
          radius = std::min(radius, o.fallback_radius_px);
          cand.clear();
          map.VisibleNear(q.pixel, radius, &cand);
          if (!cand.empty()) {
            const double zref = *ref;
            keep.clear();
            for (uint32_t c : cand)
              if (std::abs(map.point_dslr(c).z() - zref) <= o.max_depth_jump_m) keep.push_back(c);
            if (!keep.empty()) {
              q.p_dslr = Estimate(o, map, q.pixel, &keep);
              q.lifted = q.fallback = true;
              behind = i;
              ++sum.lifted_fallback;
              break;
            }
          }
          if (radius >= o.fallback_radius_px) break;
        }
      }
    }
    // Pieces: a long run of dropped samples or a jump in depth splits the strand.
    int pieces = 0;
    Strand piece;
    std::vector<float> index;
    std::vector<uint8_t> fallback;
    auto flush = [&]() {
      if (piece.points.empty()) return;
      if (int(piece.points.size()) >= o.min_points) {
        sum.points_3d += piece.points.size();
        r.strands.push_back(std::move(piece));
        r.source_strand.push_back(int(s));
        r.source_index.push_back(std::move(index));
        r.fallback.push_back(std::move(fallback));
        ++pieces;
      } else {
        ++sum.pieces_too_short;
      }
      piece = Strand();
      index.clear();
      fallback.clear();
    };
    // The samples of the current piece; its depths are regularised (depth_fit_half_window_m) when it ends.
    std::vector<const Sample*> run;
    auto end_run = [&]() {
      if (run.empty()) return;
      std::vector<double> depth_z, weight, arc_m;
      for (size_t k = 0; k < run.size(); ++k) {
        // Arc length across the ray, metres: the pixel arc times the depth over the focal length.
        const double m_per_px = run[k]->p_dslr.z() / map.dslr().fx;
        arc_m.push_back(k == 0 ? 0.0 : arc_m.back() + (run[k]->arc - run[k - 1]->arc) * m_per_px);
        depth_z.push_back(run[k]->p_dslr.z());
        weight.push_back(run[k]->fallback ? o.fallback_fit_weight : 1.0);
      }
      const std::vector<double> fitted =
          o.depth_fit_half_window_m > 0 && !thesis ? FitDepthAlongPiece(arc_m, depth_z, weight, o.depth_fit_half_window_m) : depth_z;
      for (size_t k = 0; k < run.size(); ++k) {
        const Sample& q = *run[k];
        const Eigen::Vector3d ray = map.Ray(q.pixel);
        const Eigen::Vector3d p_dslr = fitted[k] > 0 && fitted[k] != depth_z[k] ? Eigen::Vector3d(ray * (fitted[k] / ray.z())) : q.p_dslr;
        const Eigen::Vector3d p = map.rig_from_dslr() * p_dslr;
        piece.points.push_back({float(p.x()), float(p.y()), float(p.z())});
        index.push_back(q.index);
        fallback.push_back(q.fallback ? 1 : 0);
      }
      run.clear();
      flush();
    };
    const Sample* prev = nullptr;
    bool dropped_since = false;
    for (const Sample& q : samples) {
      if (!q.lifted) {
        ++sum.dropped_no_surface;
        dropped_since = true;
        continue;
      }
      if (prev && ((dropped_since && q.arc - prev->arc > o.max_gap_px) || std::abs(q.p_dslr.z() - prev->p_dslr.z()) > o.split_depth_jump_m))
        end_run();
      run.push_back(&q);
      prev = &q;
      dropped_since = false;
    }
    end_run();
    if (pieces == 0) ++sum.strands_lost;
    if (pieces > 1) ++sum.strands_split;
  }
  sum.strands_3d = r.strands.size();
  sum.termination = Termination::kConverged;
  sum.message = sum.strands_3d ? "strands lifted" : (strands.empty() ? "no 2D strands to lift" : "no 2D strand found a surface to lift onto");
  sum.time_s = watch.ElapsedS();
  return r;
}

std::vector<Eigen::Vector3f> ThinCloud(const std::vector<Eigen::Vector3f>& cloud, int keep_one_in) {
  HAIR_CHECK(keep_one_in >= 1);
  std::vector<Eigen::Vector3f> out;
  out.reserve(cloud.size() / size_t(keep_one_in) + 1);
  for (size_t i = 0; i < cloud.size(); i += size_t(keep_one_in)) out.push_back(cloud[i]);
  return out;
}

}  // namespace hair::strands
