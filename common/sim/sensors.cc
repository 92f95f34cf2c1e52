#include "common/sim/sensors.h"

#include "common/core/units.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace hair::sim {
namespace {

// Per-pixel noise for live streams must be cheap: xoshiro256+ for uniforms and an inverse-CDF
// table for Gaussians (4096 bins; the tails beyond 3.4 sigma are cut, which a sensor model can bear).
class FastNoise {
 public:
  explicit FastNoise(std::mt19937_64& seed_source) {
    for (auto& x : s_) x = seed_source() | 1;
    static const std::array<float, 4096> table = [] {
      std::array<float, 4096> t{};
      for (int i = 0; i < 4096; ++i) {
        double p = (i + 0.5) / 4096.0;
        // Inverse normal CDF by bisection on erfc: slow, but done once.
        double lo = -8, hi = 8;
        for (int k = 0; k < 60; ++k) {
          double mid = 0.5 * (lo + hi);
          (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
        }
        t[size_t(i)] = float(0.5 * (lo + hi));
      }
      return t;
    }();
    table_ = &table;
  }
  uint64_t Next() {
    uint64_t r = s_[0] + s_[3], t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = (s_[3] << 45) | (s_[3] >> 19);
    return r;
  }
  double Uniform() { return double(Next() >> 11) * (1.0 / 9007199254740992.0); }
  float Gaussian() { return (*table_)[size_t(Next() >> 52)]; }

 private:
  uint64_t s_[4];
  const std::array<float, 4096>* table_;
};

}  // namespace

Status KinectDepthOptions::Validate() const {
  if (baseline_m <= 0 || baseline_m > 0.5) return InvalidArgument("kinect: baseline_m must be in (0, 0.5] m");
  if (disparity_step_px < 0 || disparity_step_px > 1) return InvalidArgument("kinect: disparity_step_px must be 0..1");
  if (noise_k < 0 || noise_k > 0.02) return InvalidArgument("kinect: noise_k must be 0..0.02 per metre");
  if (min_depth_m <= 0 || max_depth_m <= min_depth_m) return InvalidArgument("kinect: need 0 < min_depth_m < max_depth_m");
  if (max_incidence_deg <= 0 || max_incidence_deg > 90) return InvalidArgument("kinect: max_incidence_deg must be in (0, 90]");
  if (dropout < 0 || dropout > 1 || hair_dropout < 0 || hair_dropout > 1) return InvalidArgument("kinect: dropout rates must be 0..1");
  if (!(hair_hole_signal_50 >= 0 && hair_hole_signal_50 <= 1))
    return InvalidArgument("kinect: hair_hole_signal_50 must be 0..1, got " + std::to_string(hair_hole_signal_50));
  if (!(hair_hole_steepness >= 0.5 && hair_hole_steepness <= 8))
    return InvalidArgument("kinect: hair_hole_steepness must be 0.5..8, got " + std::to_string(hair_hole_steepness));
  if (!(hair_hole_distance_exponent >= 0 && hair_hole_distance_exponent <= 4))
    return InvalidArgument("kinect: hair_hole_distance_exponent must be 0..4, got " + std::to_string(hair_hole_distance_exponent));
  if (!(hair_hole_incidence_exponent >= 0 && hair_hole_incidence_exponent <= 4))
    return InvalidArgument("kinect: hair_hole_incidence_exponent must be 0..4, got " + std::to_string(hair_hole_incidence_exponent));
  if (!(hair_hole_blob_px >= 0.5 && hair_hole_blob_px <= 20))
    return InvalidArgument("kinect: hair_hole_blob_px must be 0.5..20 pixels, got " + std::to_string(hair_hole_blob_px));
  return Status::Ok();
}

double HairIrAlbedo(const Eigen::Vector3d& c) { return std::clamp(0.04 + 0.2126 * c.x() + 0.7152 * c.y() + 0.0722 * c.z(), 0.0, 1.0); }

namespace {

// Marks the persistent hair holes in k (depth geometry): the hole probability from each hair
// pixel's pattern signal, thresholding a smooth noise field that is uniform on 0..1 at every pixel.
void DrawHairHoles(double fx, double cx, double cy, const KinectDepthOptions& o, double ir_albedo, KinectStatic* k) {
  const int W = k->width, H = k->height;
  k->hair_hole.assign(size_t(W) * H, 0);
  if (o.hair_hole_signal_50 <= 0) return;
  cv::Mat z(H, W, CV_32F, 0.f), m(H, W, CV_32F, 0.f);
  bool any = false;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      size_t j = size_t(v) * W + u;
      if (!k->hair[j] || k->z_m[j] <= 0) continue;
      z.at<float>(v, u) = k->z_m[j];
      m.at<float>(v, u) = 1.f;
      any = true;
    }
  if (!any) return;
  // The hair's envelope: its depth smoothed over the strands (sigma 3 px), whose slope gives the incidence.
  cv::Mat zs, ms;
  cv::GaussianBlur(z, zs, cv::Size(0, 0), 3.0);
  cv::GaussianBlur(m, ms, cv::Size(0, 0), 3.0);
  // The noise field: white noise blurred into blobs, scaled to unit variance, then through the normal CDF.
  std::mt19937_64 seed_source(o.hair_hole_seed);
  FastNoise noise(seed_source);
  cv::Mat field(H, W, CV_32F);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) field.at<float>(v, u) = noise.Gaussian();
  cv::GaussianBlur(field, field, cv::Size(0, 0), o.hair_hole_blob_px);
  cv::Scalar mean, sd;
  cv::meanStdDev(field, mean, sd);
  const double inv_sd = sd[0] > 0 ? 1.0 / sd[0] : 1.0;
  auto envelope = [&](int u, int v) { return double(zs.at<float>(v, u)) / std::max(1e-6, double(ms.at<float>(v, u))); };
  for (int v = 1; v + 1 < H; ++v)
    for (int u = 1; u + 1 < W; ++u) {
      size_t j = size_t(v) * W + u;
      if (!k->hair[j] || k->z_m[j] <= 0) continue;
      const double zc = k->z_m[j];
      // Ray and surface tangents of the envelope at this pixel; its normal is their cross product.
      Eigen::Vector3d ray((u - cx) / fx, (v - cy) / fx, 1.0);
      double dzu = 0.5 * (envelope(u + 1, v) - envelope(u - 1, v)), dzv = 0.5 * (envelope(u, v + 1) - envelope(u, v - 1));
      Eigen::Vector3d tu = dzu * ray + Eigen::Vector3d(zc / fx, 0, 0), tv = dzv * ray + Eigen::Vector3d(0, zc / fx, 0);
      Eigen::Vector3d n = tu.cross(tv);
      double cos_incidence = n.norm() > 0 ? std::abs(n.dot(ray)) / (n.norm() * ray.norm()) : 1.0;
      double signal = ir_albedo * std::pow(cos_incidence, o.hair_hole_incidence_exponent) * std::pow(zc, -o.hair_hole_distance_exponent);
      double p = 1.0 / (1.0 + std::pow(signal / o.hair_hole_signal_50, o.hair_hole_steepness));
      double uniform = 0.5 * std::erfc(-field.at<float>(v, u) * inv_sd / std::sqrt(2.0));
      if (uniform < p) {
        k->z_m[j] = 0.f;
        k->hair_hole[j] = 1;
      }
    }
}

}  // namespace

KinectStatic PrepareKinectDepth(const Frame& r, double fx, const Eigen::Vector2i& off, const KinectDepthOptions& o, double hair_ir_albedo) {
  const int W = r.width, H = r.height;
  KinectStatic k;
  k.width = W;
  k.height = H;
  k.bf = o.baseline_m * fx;
  k.z_m.assign(size_t(W) * H, 0.f);
  k.hair.assign(size_t(W) * H, 0);
  const double cos_max = std::cos(DegToRad(o.max_incidence_deg));
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      int su = u + off.x(), sv = v + off.y();
      if (su < 0 || sv < 0 || su >= W || sv >= H) continue;
      size_t i = r.Index(su, sv);
      double z = r.z_m[i];
      if (!std::isfinite(z) || z < o.min_depth_m || z > o.max_depth_m) continue;
      bool hair = r.material[i] == Material::kHair;
      if (!hair && !r.normal.empty()) {
        // The viewing ray from the image centre: within half a degree of the true principal point's.
        Eigen::Vector3d ray = Eigen::Vector3d((su - r.width / 2.0) / fx, (sv - r.height / 2.0) / fx, 1.0).normalized();
        if (std::abs(double(r.normal[i].cast<double>().dot(ray))) < cos_max) continue;
      }
      // Holes on the far side of depth edges, where the projector's pattern is shadowed or smeared.
      bool edge = false;
      for (auto [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-2, 0}, {2, 0}}) {
        int nu = su + du, nv = sv + dv;
        if (nu < 0 || nv < 0 || nu >= W || nv >= H) continue;
        double zn = r.z_m[r.Index(nu, nv)];
        if (std::isfinite(zn) && z - zn > o.edge_jump_ratio * z) {
          edge = true;
          break;
        }
      }
      if (edge) continue;
      size_t j = size_t(v) * W + u;
      k.z_m[j] = float(z);
      k.hair[j] = hair;
    }
  }
  // The depth image's principal point: the IR image's centre moved by the offset.
  DrawHairHoles(fx, r.width / 2.0 - off.x(), r.height / 2.0 - off.y(), o, hair_ir_albedo, &k);
  return k;
}

DepthImage SimulateKinectDepth(const KinectStatic& k, const KinectDepthOptions& o, double unit_m, std::mt19937_64& rng) {
  DepthImage out(k.width, k.height, unit_m);
  FastNoise noise(rng);
  // sigma_z = k z^2 is a constant sigma in disparity: sigma_d = k * b * f.
  const double sigma_d = o.noise_k * k.bf;
  const double inv_step = o.disparity_step_px > 0 ? 1.0 / o.disparity_step_px : 0;
  const double inv_unit = 1.0 / unit_m;
  for (size_t i = 0; i < k.z_m.size(); ++i) {
    const float z = k.z_m[i];
    if (z == 0.f) continue;
    if (noise.Uniform() < (k.hair[i] ? o.hair_dropout : o.dropout)) continue;
    double d = k.bf / z + sigma_d * noise.Gaussian();
    if (inv_step > 0) d = std::nearbyint(d * inv_step) * o.disparity_step_px;
    if (d <= 0) continue;
    double c = std::nearbyint(k.bf / d * inv_unit);
    if (c < 1 || c > 65535) continue;
    out.data[i] = uint16_t(c);
  }
  return out;
}

DepthImage SimulateKinectDepth(const Frame& r, double fx, const Eigen::Vector2i& off, const KinectDepthOptions& o, double hair_ir_albedo,
                               double unit_m, std::mt19937_64& rng) {
  return SimulateKinectDepth(PrepareKinectDepth(r, fx, off, o, hair_ir_albedo), o, unit_m, rng);
}

std::vector<uint8_t> SimulateIrImage(const Frame& r, std::mt19937_64& rng) {
  FastNoise noise(rng);
  std::vector<uint8_t> out(size_t(r.width) * r.height, 0);
  for (size_t i = 0; i < out.size(); ++i) {
    double z = r.z_m[i];
    double level = 4;
    if (std::isfinite(z)) {
      double albedo = r.material[i] == Material::kBoard ? 0.06 + 0.79 * r.board_albedo[i] : (r.material[i] == Material::kBackdrop ? 0.3 : 0.5);
      double lamp = r.normal.empty() ? 1.0 : std::abs(r.normal[i].z());
      level = 8 + 230 * albedo * lamp * std::min(1.0, 1.0 / (z * z));
    }
    out[i] = uint8_t(std::clamp(level + 3.0 * noise.Gaussian(), 0.0, 255.0));
  }
  return out;
}

Status ColorSensorOptions::Validate() const {
  if (!(noise_counts >= 0 && noise_counts <= 64))
    return InvalidArgument("colour sensor noise_counts must be 0..64, got " + std::to_string(noise_counts));
  if (!(exposure > 0 && exposure <= 16)) return InvalidArgument("colour sensor exposure must be in (0, 16], got " + std::to_string(exposure));
  return Status::Ok();
}

ColorImage DevelopColor(const Frame& r, const ColorSensorOptions& o, std::mt19937_64& rng) {
  ColorImage img(r.width, r.height);
  FastNoise noise(rng);
  uint8_t lut[4096];
  for (int k = 0; k < 4096; ++k) lut[k] = uint8_t(std::clamp(255.0 * std::pow(k / 4095.0, 1 / 2.2) + 0.5, 0.0, 255.0));
  const size_t n = size_t(r.width) * r.height;
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      double lin = std::clamp(double(r.color[i][c]) * o.exposure, 0.0, 1.0);
      double g = lut[int(lin * 4095)] + (o.noise_counts > 0 ? o.noise_counts * noise.Gaussian() : 0.0);
      img.rgb[3 * i + c] = uint8_t(std::clamp(g + 0.5, 0.0, 255.0));
    }
  }
  return img;
}

Status DslrSensorOptions::Validate() const {
  auto out_of = [](const char* name, double value, const char* range) {
    return InvalidArgument(std::string("DSLR sensor ") + name + " must be " + range + ", got " + std::to_string(value));
  };
  if (!(exposure > 0 && exposure <= 16)) return out_of("exposure", exposure, "in (0, 16]");
  if (!(focal_length_mm >= 1 && focal_length_mm <= 1000)) return out_of("focal_length_mm", focal_length_mm, "1..1000 mm");
  if (!(f_number >= 1 && f_number <= 64)) return out_of("f_number", f_number, "1..64");
  if (!(focus_distance_m > 2e-3 * focal_length_mm && focus_distance_m <= 1000))
    return out_of("focus_distance_m", focus_distance_m, "beyond twice the focal length and at most 1000 m");
  if (!(pixel_pitch_um >= 0.5 && pixel_pitch_um <= 20)) return out_of("pixel_pitch_um", pixel_pitch_um, "0.5..20 um");
  if (!(in_focus_sigma_px >= 0 && in_focus_sigma_px <= 5)) return out_of("in_focus_sigma_px", in_focus_sigma_px, "0..5 px");
  if (!(iso >= 50 && iso <= 25600)) return out_of("iso", iso, "50..25600");
  if (!(full_well_e >= 1e3 && full_well_e <= 1e6)) return out_of("full_well_e", full_well_e, "1e3..1e6 electrons");
  if (!(read_noise_e >= 0 && read_noise_e <= 100)) return out_of("read_noise_e", read_noise_e, "0..100 electrons");
  if (!(light_temperature_k >= 1700 && light_temperature_k <= 12000)) return out_of("light_temperature_k", light_temperature_k, "1700..12000 K");
  if (!(white_balance_k >= 1700 && white_balance_k <= 12000)) return out_of("white_balance_k", white_balance_k, "1700..12000 K");
  return Status::Ok();
}

namespace {

// Linear sRGB of a black body of temperature t (1667..25000 K), relative to 6504 K, green = 1:
// the Planckian locus of Kim et al. (2002) in CIE xy, then XYZ to linear sRGB.
Eigen::Vector3d BlackBodyRgb(double t) {
  auto rgb = [](double t) {
    double x = t <= 4000 ? -0.2661239e9 / (t * t * t) - 0.2343589e6 / (t * t) + 0.8776956e3 / t + 0.179910
                         : -3.0258469e9 / (t * t * t) + 2.1070379e6 / (t * t) + 0.2226347e3 / t + 0.240390;
    double y = t <= 2222   ? -1.1063814 * x * x * x - 1.34811020 * x * x + 2.18555832 * x - 0.20219683
               : t <= 4000 ? -0.9549476 * x * x * x - 1.37418593 * x * x + 2.09137015 * x - 0.16748867
                           : 3.0817580 * x * x * x - 5.87338670 * x * x + 3.75112997 * x - 0.37001483;
    Eigen::Vector3d xyz(x / y, 1.0, (1 - x - y) / y);
    Eigen::Matrix3d m;
    m << 3.2406, -1.5372, -0.4986, -0.9689, 1.8758, 0.0415, 0.0557, -0.2040, 1.0570;
    return Eigen::Vector3d(m * xyz);
  };
  Eigen::Vector3d c = rgb(t).cwiseQuotient(rgb(6504));
  return c / c.y();
}

}  // namespace

Eigen::Vector3d WhiteBalanceCast(double light_temperature_k, double white_balance_k) {
  return BlackBodyRgb(light_temperature_k).cwiseQuotient(BlackBodyRgb(white_balance_k));
}

ColorImage DevelopDslr(const Frame& r, const DslrSensorOptions& o, std::mt19937_64& rng) {
  const int W = r.width, H = r.height;
  ColorImage img(W, H);
  if (W == 0 || H == 0) return img;
  // Light on the sensor: the render under the lights' colour, at the exposure (green = the render's).
  const Eigen::Vector3d tint = BlackBodyRgb(o.light_temperature_k) * o.exposure;
  const Eigen::Vector3d wb_gain = BlackBodyRgb(o.white_balance_k).cwiseInverse();
  // Per pixel blur sigma: the in-focus MTF and the thin-lens circle of confusion in quadrature.
  // CoC diameter c = f^2 / (N (s - f)) * |d - s| / d; a uniform disc of diameter c has sigma c / 4.
  const double f_m = o.focal_length_mm * 1e-3, s_m = o.focus_distance_m;
  const double coc_scale_px = f_m * f_m / (o.f_number * (s_m - f_m)) / (o.pixel_pitch_um * 1e-6) / 4.0;
  const bool has_depth = r.z_m.size() == size_t(W) * H;
  const bool has_alpha = r.hair_alpha.size() == size_t(W) * H;
  auto hair_at = [&](size_t i) { return has_alpha && r.hair_alpha[i] > 0.02f; };
  auto sigma_at = [&](size_t i) {
    if (!has_depth) return o.in_focus_sigma_px;
    double d = std::isfinite(r.z_m[i]) ? std::max(double(r.z_m[i]), f_m * 1.01) : 1e9;
    double coc = coc_scale_px * std::abs(d - s_m) / d;
    // Shaded strands write no depth: where they cover the pixel, the hair (at the focus) is what is seen.
    if (hair_at(i)) coc = 0;
    return std::sqrt(o.in_focus_sigma_px * o.in_focus_sigma_px + coc * coc);
  };
  // Blur levels: sigma grows by 1.5x from the in-focus sigma; each pixel blends the two levels around
  // its own sigma (a gather approximation of the scattered discs). Done in strips of rows to stay small.
  const double max_sigma = has_depth ? std::sqrt(o.in_focus_sigma_px * o.in_focus_sigma_px + coc_scale_px * coc_scale_px) : o.in_focus_sigma_px;
  std::vector<double> levels{o.in_focus_sigma_px};
  while (levels.back() < max_sigma - 1e-6) levels.push_back(std::max(levels.back() + 0.4, levels.back() * 1.5));
  const int margin = int(std::ceil(4 * levels.back())) + 2;
  const int strip = 256;
  // The sensor: shot noise (Poisson, as a Gaussian of variance = electrons) and read noise, both in
  // electrons, at a saturation level that falls with ISO; then the white balance and the tone curve.
  const double sat_e = o.full_well_e * 100.0 / o.iso, read2 = o.read_noise_e * o.read_noise_e;
  FastNoise noise(rng);
  uint8_t lut[4096];
  for (int k = 0; k < 4096; ++k) lut[k] = uint8_t(std::clamp(255.0 * std::pow(k / 4095.0, 1 / 2.2) + 0.5, 0.0, 255.0));
  std::vector<float> sigma(size_t(strip) * W);
  // Strip buffers, allocated once (fresh large allocations per strip cost more in page faults than the blur).
  const int rows = std::min(H, strip + 2 * margin);
  cv::Mat level_buf(rows, W, CV_32FC3), full_buf(rows, W, CV_32FC3), sharp_buf(rows, W, CV_32FC3), weight_buf(rows, W, CV_32F);
  cv::Mat acc_buf(strip, W, CV_32FC3), normalised_buf(strip, W, CV_32FC3);
  for (int y0 = 0; y0 < H; y0 += strip) {
    const int y1 = std::min(H, y0 + strip);
    const int a0 = std::max(0, y0 - margin), a1 = std::min(H, y1 + margin);
    float strip_max = 0;
    for (int v = y0; v < y1; ++v)
      for (int u = 0; u < W; ++u) strip_max = std::max(strip_max, sigma[size_t(v - y0) * W + u] = float(sigma_at(r.Index(u, v))));
    cv::Mat level = level_buf.rowRange(0, a1 - a0);
    for (int v = a0; v < a1; ++v) {
      auto* row = level.ptr<cv::Vec3f>(v - a0);
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector3f& c = r.color[r.Index(u, v)];
        row[u] = cv::Vec3f(float(c.x() * tint.x()), float(c.y() * tint.y()), float(c.z() * tint.z()));
      }
    }
    // Levels past the first blur what lies behind the hair without the hair in it (a normalised
    // convolution that leaves hair-covered pixels out), so in-focus strands do not smear over the backdrop.
    cv::Mat full = full_buf.rowRange(0, a1 - a0), weight = weight_buf.rowRange(0, a1 - a0), sharp = sharp_buf.rowRange(0, a1 - a0);
    level.copyTo(full);
    bool any_hair = false;
    for (int v = a0; v < a1; ++v) {
      auto* px = level.ptr<cv::Vec3f>(v - a0);
      auto* w = weight.ptr<float>(v - a0);
      for (int u = 0; u < W; ++u) {
        const bool hair = hair_at(r.Index(u, v));
        any_hair |= hair;
        w[u] = hair ? 0.f : 1.f;
        if (hair) px[u] = cv::Vec3f(0, 0, 0);
      }
    }
    // level now holds the weighted colour; sharp the first level, of the full colour.
    {
      if (levels[0] > 0)
        cv::GaussianBlur(full, sharp, cv::Size(0, 0), levels[0], levels[0], cv::BORDER_REFLECT);
      else
        full.copyTo(sharp);
    }
    cv::Mat acc = acc_buf.rowRange(0, y1 - y0), normalised = normalised_buf.rowRange(0, y1 - y0);
    acc.setTo(cv::Scalar::all(0));
    for (size_t l = 0; l < levels.size(); ++l) {
      if (l > 0) {
        if (levels[l - 1] > strip_max) break;
        const double step = l == 1 ? levels[1] : std::sqrt(levels[l] * levels[l] - levels[l - 1] * levels[l - 1]);
        cv::GaussianBlur(level, level, cv::Size(0, 0), step, step, cv::BORDER_REFLECT);
        if (any_hair) cv::GaussianBlur(weight, weight, cv::Size(0, 0), step, step, cv::BORDER_REFLECT);
        for (int v = y0; v < y1; ++v) {
          const auto* src = level.ptr<cv::Vec3f>(v - a0);
          const float* w = weight.ptr<float>(v - a0);
          auto* dst = normalised.ptr<cv::Vec3f>(v - y0);
          const auto* fallback = sharp.ptr<cv::Vec3f>(v - a0);
          for (int u = 0; u < W; ++u) {
            if (!any_hair)
              dst[u] = src[u];
            else if (w[u] > 1e-3f)
              dst[u] = src[u] * (1.f / w[u]);
            else
              dst[u] = fallback[u];
          }
        }
      }
      const bool first = l == 0;
      const double lo = l > 0 ? levels[l - 1] : -1, here = levels[l], hi = l + 1 < levels.size() ? levels[l + 1] : 1e9;
      for (int v = y0; v < y1; ++v) {
        const cv::Vec3f* src = first ? sharp.ptr<cv::Vec3f>(v - a0) : normalised.ptr<cv::Vec3f>(v - y0);
        cv::Vec3f* dst = acc.ptr<cv::Vec3f>(v - y0);
        const float* sg = &sigma[size_t(v - y0) * W];
        for (int u = 0; u < W; ++u) {
          double s = sg[u], w;
          if (s <= here)
            w = l == 0 || s <= lo ? (l == 0 ? 1.0 : 0.0) : (s - lo) / (here - lo);
          else
            w = s >= hi ? (l + 1 == levels.size() ? 1.0 : 0.0) : (hi - s) / (hi - here);
          if (w > 0) dst[u] += float(w) * src[u];
        }
      }
    }
    for (int v = y0; v < y1; ++v) {
      const cv::Vec3f* row = acc.ptr<cv::Vec3f>(v - y0);
      uint8_t* out = &img.rgb[3 * r.Index(0, v)];
      for (int u = 0; u < W; ++u)
        for (int c = 0; c < 3; ++c) {
          double e = std::clamp(double(row[u][c]), 0.0, 1.0) * sat_e;
          e += std::sqrt(e + read2) * noise.Gaussian();
          double lin = std::clamp(std::clamp(e / sat_e, 0.0, 1.0) * wb_gain[c], 0.0, 1.0);
          out[3 * u + c] = lut[int(lin * 4095 + 0.5)];
        }
    }
  }
  return img;
}

}  // namespace hair::sim
