#include "server/eval/realism.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace hair::eval {
namespace {

// Linear interpolation between the two nearest ranks (numpy's default), p in 0..100.
double Percentile(std::vector<float> v, double p) {
  const double pos = p / 100.0 * double(v.size() - 1);
  const size_t i = size_t(pos);
  std::nth_element(v.begin(), v.begin() + long(i), v.end());
  const double lo = v[i];
  if (i + 1 >= v.size()) return lo;
  const double hi = *std::min_element(v.begin() + long(i) + 1, v.end());
  return lo + (pos - double(i)) * (hi - lo);
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string Fixed(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", x);
  return b;
}

// (l1 - l2) / (l1 + l2) per pixel of the hair mask whose tensor trace passes the threshold.
std::vector<float> Coherence(const RealismOptions& o, const cv::Mat& grey, const cv::Mat& hair) {
  cv::Mat g, gx, gy;
  grey.convertTo(g, CV_32F);
  cv::GaussianBlur(g, g, cv::Size(), o.gradient_sigma_px);
  cv::Sobel(g, gx, CV_32F, 1, 0, 3);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3);
  cv::Mat jxx = gx.mul(gx), jxy = gx.mul(gy), jyy = gy.mul(gy);
  for (cv::Mat* j : {&jxx, &jxy, &jyy}) cv::GaussianBlur(*j, *j, cv::Size(), o.tensor_sigma_px);
  const cv::Mat trace = jxx + jyy;
  double max_trace = 0;
  cv::minMaxLoc(trace, nullptr, &max_trace);
  const double min_trace = std::max(o.min_trace_fraction * max_trace, 1e-30);
  std::vector<float> out;
  for (int y = 0; y < hair.rows; ++y)
    for (int x = 0; x < hair.cols; ++x) {
      const float t = trace.at<float>(y, x);
      if (!hair.at<uint8_t>(y, x) || t < min_trace) continue;
      const float a = jxx.at<float>(y, x), b = jxy.at<float>(y, x), c = jyy.at<float>(y, x);
      out.push_back(std::sqrt((a - c) * (a - c) + 4 * b * b) / t);  // l1 - l2 over l1 + l2
    }
  return out;
}

}  // namespace

Status RealismOptions::Validate() const {
  if (mask_width_px < 16) return InvalidArgument("mask_width_px must be at least 16, got " + std::to_string(mask_width_px));
  if (erode_px < 1 || erode_px % 2 == 0) return InvalidArgument("erode_px must be odd and >= 1, got " + std::to_string(erode_px));
  if (!(gradient_sigma_px > 0) || !(tensor_sigma_px > 0) || !(fine_sigma_px > 0))
    return InvalidArgument("gradient_sigma_px, tensor_sigma_px and fine_sigma_px must be positive");
  if (!(min_trace_fraction >= 0 && min_trace_fraction < 1)) return InvalidArgument("min_trace_fraction must be in [0, 1)");
  if (!(coherent_above >= 0 && coherent_above < 1)) return InvalidArgument("coherent_above must be in [0, 1)");
  if (!(spread_low_percentile >= 0 && spread_low_percentile < spread_high_percentile && spread_high_percentile <= 100))
    return InvalidArgument("spread percentiles must satisfy 0 <= low < high <= 100");
  return Status::Ok();
}

Result<RealismStats> MeasureHairRealism(const RealismOptions& o, const ColorImage& image, std::span<const uint8_t> mask) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
    return InvalidArgument("the image is empty or its pixels do not match its size");
  if (mask.size() != size_t(image.width) * size_t(image.height))
    return InvalidArgument("the mask has " + std::to_string(mask.size()) + " pixels, the image " + std::to_string(image.width) + "x" +
                           std::to_string(image.height));
  RealismStats s;
  try {
    const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
    const cv::Mat m0(image.height, image.width, CV_8U, const_cast<uint8_t*>(mask.data()));
    const cv::Mat hair0 = m0 > 0;  // 0 / 255
    const cv::Rect box = cv::boundingRect(hair0);
    if (box.width == 0) return InvalidArgument("the hair mask is empty");
    s.scale = double(o.mask_width_px) / box.width;
    cv::Mat small, hair;
    cv::resize(rgb, small, cv::Size(), s.scale, s.scale, cv::INTER_AREA);
    // The mask by the same factor and interpolation; a pixel is hair when at least half its area was.
    cv::resize(hair0, hair, small.size(), 0, 0, cv::INTER_AREA);
    hair = hair > 127;
    cv::erode(hair, hair, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(o.erode_px, o.erode_px)));
    s.pixels = cv::countNonZero(hair);
    if (s.pixels == 0)
      return InvalidArgument("nothing of the hair mask is left after eroding it by " + std::to_string(o.erode_px) + "x" + std::to_string(o.erode_px) +
                             " px at " + std::to_string(o.mask_width_px) + " px wide: the hair region is too thin");

    // RGB2* on RGB data is BGR2* on the same pixels in OpenCV's order.
    cv::Mat grey, lab, lightness, blurred;
    cv::cvtColor(small, grey, cv::COLOR_RGB2GRAY);
    const std::vector<float> coherence = Coherence(o, grey, hair);
    cv::cvtColor(small, lab, cv::COLOR_RGB2Lab);
    cv::extractChannel(lab, lightness, 0);
    lightness.convertTo(lightness, CV_32F, 100.0 / 255.0);  // 8-bit Lab holds L* x 255/100
    cv::GaussianBlur(lightness, blurred, cv::Size(), o.fine_sigma_px);
    const cv::Mat fine = lightness - blurred;

    std::vector<float> l;
    l.reserve(size_t(s.pixels));
    double sum = 0, sum2 = 0;
    for (int y = 0; y < hair.rows; ++y)
      for (int x = 0; x < hair.cols; ++x) {
        if (!hair.at<uint8_t>(y, x)) continue;
        l.push_back(lightness.at<float>(y, x));
        const double f = fine.at<float>(y, x);
        sum += f;
        sum2 += f * f;
      }
    s.median_lightness = Percentile(l, 50);
    if (!(s.median_lightness > 0)) return InvalidArgument("the hair pixels' median L* is 0 (black): spread and fine contrast are undefined");
    s.luminance_spread = (Percentile(l, o.spread_high_percentile) - Percentile(l, o.spread_low_percentile)) / s.median_lightness;
    const double mean = sum / s.pixels;
    s.fine_contrast = std::sqrt(std::max(0.0, sum2 / s.pixels - mean * mean)) / s.median_lightness;

    s.coherence_pixels = int(coherence.size());
    if (!coherence.empty()) {
      s.median_coherence = Percentile(coherence, 50);
      s.coherent_share =
          double(std::count_if(coherence.begin(), coherence.end(), [&](float c) { return c > o.coherent_above; })) / double(coherence.size());
    }
  } catch (const cv::Exception& e) {
    return Internal(std::string("OpenCV: ") + e.what());
  }
  return s;
}

RealismStats MedianRealism(const std::vector<RealismStats>& stats) {
  RealismStats m;
  auto med = [&](double RealismStats::*f) {
    std::vector<double> v;
    for (const auto& s : stats) v.push_back(s.*f);
    return Median(v);
  };
  m.median_coherence = med(&RealismStats::median_coherence);
  m.coherent_share = med(&RealismStats::coherent_share);
  m.luminance_spread = med(&RealismStats::luminance_spread);
  m.fine_contrast = med(&RealismStats::fine_contrast);
  m.median_lightness = med(&RealismStats::median_lightness);
  m.scale = med(&RealismStats::scale);
  for (const auto& s : stats) {
    m.pixels += s.pixels;
    m.coherence_pixels += s.coherence_pixels;
  }
  return m;
}

Status RealismTargets::Validate() const {
  for (double v :
       {straight_min_median_coherence, straight_min_coherent_share, curly_min_median_coherence, curly_max_median_coherence, curly_min_coherent_share})
    if (!(v >= 0 && v <= 1)) return InvalidArgument("coherence targets must be in [0, 1]");
  if (curly_min_median_coherence > curly_max_median_coherence) return InvalidArgument("curly coherence: min must not exceed max");
  if (!(min_luminance_spread >= 0) || !(min_fine_contrast >= 0)) return InvalidArgument("spread and fine-contrast targets must be >= 0");
  return Status::Ok();
}

Result<std::vector<RealismTargetCheck>> CheckRealismTargets(const RealismTargets& t, std::string_view style, const RealismStats& s) {
  HAIR_RETURN_IF_ERROR(t.Validate());
  auto at_least = [](const char* name, double value, double min) { return RealismTargetCheck{name, ">= " + Fixed(min), value, value >= min}; };
  std::vector<RealismTargetCheck> out;
  if (style == "straight" || style == "wavy") {
    out.push_back(at_least("median_coherence", s.median_coherence, t.straight_min_median_coherence));
    out.push_back(at_least("coherent_share", s.coherent_share, t.straight_min_coherent_share));
  } else if (style == "curly") {
    const double c = s.median_coherence;
    out.push_back({"median_coherence", "in [" + Fixed(t.curly_min_median_coherence) + ", " + Fixed(t.curly_max_median_coherence) + "]", c,
                   c >= t.curly_min_median_coherence && c <= t.curly_max_median_coherence});
    out.push_back(at_least("coherent_share", s.coherent_share, t.curly_min_coherent_share));
  } else {
    return InvalidArgument("unknown hair style '" + std::string(style) + "': expected straight, wavy or curly");
  }
  out.push_back(at_least("luminance_spread", s.luminance_spread, t.min_luminance_spread));
  out.push_back(at_least("fine_contrast", s.fine_contrast, t.min_fine_contrast));
  return out;
}

}  // namespace hair::eval
