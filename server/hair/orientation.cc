#include "server/hair/orientation.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "common/core/stopwatch.h"

namespace hair::strands {
namespace {

constexpr double kPi = std::numbers::pi;

// One filtering of `input` (CV_32F) by the bank: per pixel the stripe angle and the raw
// confidence (best response less the bank's mean), grey levels of `input`.
void FilterBank(const OrientationOptions& o, const cv::Mat& input, cv::Mat* angle, cv::Mat* raw) {
  const int n = o.num_orientations;
  const double gamma = 1.0 / o.gabor_elongation;
  const int half = int(std::ceil(3.0 * o.gabor_sigma_px * o.gabor_elongation));
  std::vector<cv::Mat> resp(static_cast<size_t>(n));
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      // OpenCV's wave runs along theta, so its stripes lie at theta + pi/2.
      cv::Mat k = cv::getGaborKernel(cv::Size(2 * half + 1, 2 * half + 1), o.gabor_sigma_px, kPi * i / n, o.gabor_wavelength_px, gamma, 0, CV_32F);
      k -= cv::mean(k)[0];  // no response to flat shading
      cv::filter2D(input, resp[size_t(i)], CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
      resp[size_t(i)] = cv::abs(resp[size_t(i)]);
    }
  });
  angle->create(input.size(), CV_32F);
  raw->create(input.size(), CV_32F);
  std::vector<const float*> rows(static_cast<size_t>(n));
  for (int y = 0; y < input.rows; ++y) {
    for (int i = 0; i < n; ++i) rows[size_t(i)] = resp[size_t(i)].ptr<float>(y);
    float* a = angle->ptr<float>(y);
    float* c = raw->ptr<float>(y);
    for (int x = 0; x < input.cols; ++x) {
      int best = 0;
      float fmax = rows[0][x], sum = 0;
      for (int i = 0; i < n; ++i) {
        const float f = rows[size_t(i)][x];
        sum += f;
        if (f > fmax) fmax = f, best = i;
      }
      // Parabola through the best bin and its neighbours (the bank is circular over pi).
      const float fm = rows[size_t((best + n - 1) % n)][x], fp = rows[size_t((best + 1) % n)][x];
      const float den = fm - 2 * fmax + fp;
      const double delta = den < 0 ? std::clamp(0.5 * (fm - fp) / den, -0.5, 0.5) : 0.0;
      double th = (best + delta) * kPi / n + kPi / 2;
      th = std::fmod(th, kPi);
      if (th < 0) th += kPi;
      a[x] = float(th);
      c[x] = fmax - sum / float(n);
    }
  }
}

// One refinement pass (our form of Paris et al.'s and Chai et al.'s re-filtering): the field
// itself filtered by the bank's orientations, each with a line kernel along it. For each
// orientation t the response is the mean of c cos(2 (a - t)) along the line, so a pixel keeps
// the orientation its neighbours along the strand agree on, and its confidence is scaled by how
// much they agree (that mean over the neighbours' plain mean confidence, clamped to 0..1); a lone
// wrong angle, or one across a strand's direction, loses.
void RefineField(const OrientationOptions& o, cv::Mat* angle, cv::Mat* conf) {
  const int n = o.refine_orientations;
  cv::Mat vx(angle->size(), CV_32F), vy(angle->size(), CV_32F);
  for (int y = 0; y < angle->rows; ++y)
    for (int x = 0; x < angle->cols; ++x) {
      const float a = angle->at<float>(y, x), c = conf->at<float>(y, x);
      vx.at<float>(y, x) = c * std::cos(2 * a);
      vy.at<float>(y, x) = c * std::sin(2 * a);
    }
  const double along = o.refine_length_px, across = 0.7;
  const int half = int(std::ceil(2.5 * along));
  std::vector<cv::Mat> resp(static_cast<size_t>(n));
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      const double t = kPi * i / n;
      const Eigen::Vector2d u(std::cos(t), std::sin(t));
      cv::Mat k(2 * half + 1, 2 * half + 1, CV_32F);
      for (int y = -half; y <= half; ++y)
        for (int x = -half; x <= half; ++x) {
          const double s = u.x() * x + u.y() * y, q = -u.y() * x + u.x() * y;
          k.at<float>(y + half, x + half) = float(std::exp(-0.5 * (s * s / (along * along) + q * q / (across * across))));
        }
      k /= cv::sum(k)[0];
      cv::Mat fx, fy;
      cv::filter2D(vx, fx, CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
      cv::filter2D(vy, fy, CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
      resp[size_t(i)] = fx * std::cos(2 * t) + fy * std::sin(2 * t);
    }
  });
  // The confidence the neighbours could give at most, were they all at this pixel's angle.
  cv::Mat mean_conf;
  cv::GaussianBlur(*conf, mean_conf, cv::Size(), along);
  std::vector<const float*> rows(static_cast<size_t>(n));
  for (int y = 0; y < angle->rows; ++y) {
    for (int i = 0; i < n; ++i) rows[size_t(i)] = resp[size_t(i)].ptr<float>(y);
    float* a = angle->ptr<float>(y);
    float* c = conf->ptr<float>(y);
    const float* m = mean_conf.ptr<float>(y);
    for (int x = 0; x < angle->cols; ++x) {
      int best = 0;
      for (int i = 1; i < n; ++i)
        if (rows[size_t(i)][x] > rows[size_t(best)][x]) best = i;
      const float f0 = rows[size_t(best)][x], fm = rows[size_t((best + n - 1) % n)][x], fp = rows[size_t((best + 1) % n)][x];
      const float den = fm - 2 * f0 + fp;
      const double delta = den < 0 ? std::clamp(0.5 * (fm - fp) / den, -0.5, 0.5) : 0.0;
      double th = std::fmod((best + delta) * kPi / n, kPi);
      if (th < 0) th += kPi;
      a[x] = float(th);
      // The pixel's own confidence times its neighbours' agreement (0..1).
      c[x] *= m[x] > 1e-6f ? std::clamp(f0 / m[x], 0.f, 1.f) : 0.f;
    }
  }
}

// Linear interpolation between ranks, p in 0..100; 0 for no values.
double Percentile(std::vector<float> v, double p) {
  if (v.empty()) return 0;
  const size_t i = std::min(v.size() - 1, size_t(p / 100.0 * double(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + long(i), v.end());
  return v[i];
}

}  // namespace

Status OrientationOptions::Validate() const {
  if (num_orientations < 16 || num_orientations > 180)
    return InvalidArgument("num_orientations must be in 16..180, got " + std::to_string(num_orientations));
  if (!(gabor_sigma_px >= 0.5 && gabor_sigma_px <= 20))
    return InvalidArgument("gabor_sigma_px must be in 0.5..20, got " + std::to_string(gabor_sigma_px));
  if (!(gabor_elongation >= 1 && gabor_elongation <= 10))
    return InvalidArgument("gabor_elongation must be in 1..10, got " + std::to_string(gabor_elongation));
  if (!(gabor_wavelength_px >= 2 && gabor_wavelength_px <= 40))
    return InvalidArgument("gabor_wavelength_px must be in 2..40, got " + std::to_string(gabor_wavelength_px));
  if (refinement_passes < 0 || refinement_passes > 5)
    return InvalidArgument("refinement_passes must be in 0..5, got " + std::to_string(refinement_passes));
  if (working_width_px < 16) return InvalidArgument("working_width_px must be at least 16, got " + std::to_string(working_width_px));
  if (crop_margin_px < 0) return InvalidArgument("crop_margin_px must be >= 0, got " + std::to_string(crop_margin_px));
  if (!(refine_length_px >= 0.5 && refine_length_px <= 20))
    return InvalidArgument("refine_length_px must be in 0.5..20, got " + std::to_string(refine_length_px));
  if (refine_orientations < 8 || refine_orientations > 180)
    return InvalidArgument("refine_orientations must be in 8..180, got " + std::to_string(refine_orientations));
  if (!(smoothing_sigma_px >= 0 && smoothing_sigma_px <= 10))
    return InvalidArgument("smoothing_sigma_px must be in 0..10, got " + std::to_string(smoothing_sigma_px));
  if (!(min_response > 0 && min_response <= 255)) return InvalidArgument("min_response must be in (0, 255], got " + std::to_string(min_response));
  return Status::Ok();
}

Result<OrientationResult> ComputeOrientationField(const OrientationOptions& o, const ColorImage& photo, const Mask& mask) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (photo.width <= 0 || photo.height <= 0 || photo.rgb.size() != size_t(photo.width) * size_t(photo.height) * 3)
    return InvalidArgument("ComputeOrientationField: the photo is empty or its pixels do not match its " + std::to_string(photo.width) + "x" +
                           std::to_string(photo.height) + " size");
  if (!mask.empty() && (mask.width != photo.width || mask.height != photo.height || mask.data.size() != size_t(mask.width) * mask.height))
    return InvalidArgument("ComputeOrientationField: the mask is " + std::to_string(mask.width) + "x" + std::to_string(mask.height) +
                           ", expected the photo's " + std::to_string(photo.width) + "x" + std::to_string(photo.height) + " (or no mask)");
  const Stopwatch watch;
  OrientationResult out;
  auto& s = out.summary;
  try {
    const int ww = std::min(photo.width, o.working_width_px);
    const double scale = double(ww) / photo.width;
    const int wh = std::max(1, int(std::lround(photo.height * scale)));
    out.scale = scale;

    cv::Mat rgb(photo.height, photo.width, CV_8UC3, const_cast<uint8_t*>(photo.rgb.data()));
    cv::Mat hair_full = mask.empty() ? cv::Mat(photo.height, photo.width, CV_8U, cv::Scalar(255))
                                     : cv::Mat(mask.height, mask.width, CV_8U, const_cast<uint8_t*>(mask.data.data()));
    const cv::Rect full_box = cv::boundingRect(hair_full);
    if (full_box.area() == 0) return InvalidArgument("ComputeOrientationField: the mask has no pixel set");

    // The working-level box around the mask, then the matching full-resolution crop.
    const int m = o.crop_margin_px;
    const int x0 = std::max(0, int(std::floor(full_box.x * scale)) - m), y0 = std::max(0, int(std::floor(full_box.y * scale)) - m);
    const int x1 = std::min(ww, int(std::ceil((full_box.x + full_box.width) * scale)) + m);
    const int y1 = std::min(wh, int(std::ceil((full_box.y + full_box.height) * scale)) + m);
    const cv::Rect box(x0, y0, x1 - x0, y1 - y0);
    const cv::Rect full_crop(cv::Point(int(std::floor(x0 / scale)), int(std::floor(y0 / scale))),
                             cv::Point(std::min(photo.width, int(std::ceil(x1 / scale))), std::min(photo.height, int(std::ceil(y1 / scale)))));
    cv::Mat grey_full, grey, hair;
    cv::cvtColor(rgb(full_crop), grey_full, cv::COLOR_RGB2GRAY);
    // Resize the crop so that its working-level pixel grid matches the whole photo's.
    const double fx = scale, fy = double(wh) / photo.height;
    cv::Mat warp = (cv::Mat_<double>(2, 3) << fx, 0, (full_crop.x * fx - x0) + 0.5 * fx - 0.5, 0, fy, (full_crop.y * fy - y0) + 0.5 * fy - 0.5);
    if (scale < 1) {
      cv::Mat blurred;
      const double sigma = 0.5 / scale;  // anti-aliasing before the sampling, about INTER_AREA's
      cv::GaussianBlur(grey_full, blurred, cv::Size(), sigma);
      cv::warpAffine(blurred, grey, warp, box.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    } else {
      grey = grey_full;
    }
    cv::warpAffine(hair_full(full_crop), hair, warp, box.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    cv::Mat input;
    grey.convertTo(input, CV_32F);

    cv::Mat angle, conf, raw;
    FilterBank(o, input, &angle, &raw);
    std::vector<float> inside;
    inside.reserve(size_t(cv::countNonZero(hair)));
    for (int y = 0; y < raw.rows; ++y)
      for (int x = 0; x < raw.cols; ++x)
        if (hair.at<uint8_t>(y, x)) inside.push_back(raw.at<float>(y, x));
    s.response_scale = std::max(Percentile(std::move(inside), 99.0), o.min_response);
    cv::min(raw / s.response_scale, 1.0, conf);
    s.passes = 1 + o.refinement_passes;
    for (int pass = 0; pass < o.refinement_passes; ++pass) RefineField(o, &angle, &conf);
    if (o.smoothing_sigma_px > 0) {
      cv::Mat vx(angle.size(), CV_32F), vy(angle.size(), CV_32F);
      for (int y = 0; y < angle.rows; ++y)
        for (int x = 0; x < angle.cols; ++x) {
          const float a = angle.at<float>(y, x), c = conf.at<float>(y, x);
          vx.at<float>(y, x) = c * std::cos(2 * a);
          vy.at<float>(y, x) = c * std::sin(2 * a);
        }
      cv::GaussianBlur(vx, vx, cv::Size(), o.smoothing_sigma_px);
      cv::GaussianBlur(vy, vy, cv::Size(), o.smoothing_sigma_px);
      for (int y = 0; y < angle.rows; ++y)
        for (int x = 0; x < angle.cols; ++x) {
          double a = 0.5 * std::atan2(vy.at<float>(y, x), vx.at<float>(y, x));
          if (a < 0) a += kPi;
          angle.at<float>(y, x) = float(std::min(a, std::nextafter(kPi, 0.0)));
        }
    }

    OrientationField& f = out.field;
    f.width = ww;
    f.height = wh;
    f.angle_rad.assign(size_t(ww) * wh, 0.f);
    f.confidence.assign(size_t(ww) * wh, 0.f);
    double sum = 0;
    int count = 0;
    for (int y = 0; y < box.height; ++y)
      for (int x = 0; x < box.width; ++x) {
        const size_t i = size_t(y + y0) * ww + size_t(x + x0);
        f.angle_rad[i] = angle.at<float>(y, x);
        f.confidence[i] = conf.at<float>(y, x);
        if (hair.at<uint8_t>(y, x)) sum += conf.at<float>(y, x), ++count;
      }
    s.working_width_px = ww;
    s.working_height_px = wh;
    s.filtered_box = {x0, y0, box.width, box.height};
    s.mean_mask_confidence = count ? sum / count : 0;
  } catch (const cv::Exception& e) {
    return Internal(std::string("ComputeOrientationField: OpenCV: ") + e.what());
  }
  s.termination = Termination::kConverged;
  s.message = "orientation field of " + std::to_string(s.filtered_box.width) + "x" + std::to_string(s.filtered_box.height) + " px at scale " +
              std::to_string(out.scale) + ", " + std::to_string(s.passes) + " passes";
  s.time_s = watch.ElapsedS();
  return out;
}

}  // namespace hair::strands
