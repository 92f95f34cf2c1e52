#include "server/hair/smoothing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/core/stopwatch.h"
#include "server/hair/spline.h"

namespace hair::strands {

Status SmoothingOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("smoothing options: " + m); };
  if (samples < 3) return bad("samples must be >= 3, got " + std::to_string(samples));
  if (median_window < 1 || median_window % 2 == 0) return bad("median_window must be odd and >= 1, got " + std::to_string(median_window));
  if (average_window < 1 || average_window % 2 == 0) return bad("average_window must be odd and >= 1, got " + std::to_string(average_window));
  if (!(max_sample_spacing_m == 0 || (max_sample_spacing_m >= 0.0005 && max_sample_spacing_m <= 0.05)))
    return bad("max_sample_spacing_m must be 0 or 0.0005..0.05 m, got " + std::to_string(max_sample_spacing_m));
  if (control_points < 2) return bad("control_points must be >= 2, got " + std::to_string(control_points));
  return Status::Ok();
}

std::string SmoothingSummary::BriefReport() const {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "%zu strands -> %zu (%zu dropped), mean RMS shift %.2f mm; ", strands_in, strands_out, dropped,
                mean_rms_shift_m * 1e3);
  return buf + StageSummary::BriefReport();
}

namespace {

int HalfWindowAt(int i, int n, int window) { return std::min({window / 2, i, n - 1 - i}); }

}  // namespace

std::vector<Eigen::Vector3d> MedianFilter(const std::vector<Eigen::Vector3d>& p, int window) {
  const int n = int(p.size());
  std::vector<Eigen::Vector3d> out(p.size());
  std::vector<double> v;
  for (int i = 0; i < n; ++i) {
    const int h = HalfWindowAt(i, n, window);
    for (int d = 0; d < 3; ++d) {
      v.clear();
      for (int k = i - h; k <= i + h; ++k) v.push_back(p[k][d]);
      std::nth_element(v.begin(), v.begin() + h, v.end());  // 2h + 1 values: the median is the h-th
      out[i][d] = v[h];
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> MovingAverage(const std::vector<Eigen::Vector3d>& p, int window) {
  const int n = int(p.size());
  std::vector<Eigen::Vector3d> out(p.size());
  for (int i = 0; i < n; ++i) {
    const int h = HalfWindowAt(i, n, window);
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int k = i - h; k <= i + h; ++k) s += p[k];
    out[i] = s / double(2 * h + 1);  // (4.18)
  }
  return out;
}

std::vector<Eigen::Vector3d> ResampleByArcLength(const std::vector<Eigen::Vector3d>& p, int count) {
  if (p.size() < 2 || count < 2) return p;
  std::vector<double> s(p.size(), 0.0);
  for (size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
  const double total = s.back();
  std::vector<Eigen::Vector3d> out;
  out.reserve(count);
  out.push_back(p.front());
  size_t k = 1;
  for (int i = 1; i + 1 < count; ++i) {
    const double target = total * i / (count - 1);
    while (k + 1 < p.size() && s[k] < target) ++k;
    const double len = s[k] - s[k - 1];
    const double f = len > 0 ? (target - s[k - 1]) / len : 0;
    out.push_back(p[k - 1] + f * (p[k] - p[k - 1]));
  }
  out.push_back(p.back());
  return out;
}

Result<SmoothingResult> SmoothStrands(const SmoothingOptions& o, const std::vector<Strand>& strands) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  SmoothingResult result;
  SmoothingSummary& sum = result.summary;
  sum.strands_in = strands.size();
  double shift_sum = 0;
  for (size_t i = 0; i < strands.size(); ++i) {
    for (const auto& q : strands[i].points)
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
        return InvalidArgument("smoothing: strand " + std::to_string(i) + " has a non-finite point");
    auto spline = StrandSpline::Fit(strands[i]);
    if (!spline.ok() || spline->Length() <= 0) {
      ++sum.dropped;
      continue;
    }
    int count = o.samples;
    if (o.max_sample_spacing_m > 0) count = std::max(count, int(std::ceil(spline->Length() / o.max_sample_spacing_m)) + 1);
    const std::vector<Eigen::Vector3d> samples = spline->SampleByArcLength(count);
    const std::vector<Eigen::Vector3d> smooth = MovingAverage(MedianFilter(samples, o.median_window), o.average_window);
    double sq = 0;
    for (size_t k = 0; k < samples.size(); ++k) sq += (smooth[k] - samples[k]).squaredNorm();
    shift_sum += std::sqrt(sq / double(samples.size()));
    // The control points follow the spline through the filtered samples, not their polyline.
    std::vector<Eigen::Vector3d> control;
    auto smooth_spline = StrandSpline::Fit(smooth);
    if (smooth_spline.ok())
      control = smooth_spline->SampleByArcLength(o.control_points);
    else
      control = ResampleByArcLength(smooth, o.control_points);
    result.strands.push_back(ToStrand(control));
    result.source.push_back(int(i));
  }
  sum.strands_out = result.strands.size();
  sum.mean_rms_shift_m = sum.strands_out ? shift_sum / double(sum.strands_out) : 0;
  sum.termination = Termination::kConverged;
  sum.message = "smoothed " + std::to_string(sum.strands_out) + " strands";
  sum.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::strands
