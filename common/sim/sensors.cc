#include "common/sim/sensors.h"

#include "common/core/units.h"

#include <algorithm>
#include <array>
#include <cmath>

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
  return Status::Ok();
}

KinectStatic PrepareKinectDepth(const Frame& r, double fx, const Eigen::Vector2i& off, const KinectDepthOptions& o) {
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

DepthImage SimulateKinectDepth(const Frame& r, double fx, const Eigen::Vector2i& off, const KinectDepthOptions& o, double unit_m,
                               std::mt19937_64& rng) {
  return SimulateKinectDepth(PrepareKinectDepth(r, fx, off, o), o, unit_m, rng);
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

}  // namespace hair::sim
