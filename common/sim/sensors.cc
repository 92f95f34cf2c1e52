#include "common/sim/sensors.h"

#include <algorithm>
#include <cmath>

namespace hair::sim {

Status KinectDepthOptions::Validate() const {
  if (baseline_m <= 0 || baseline_m > 0.5) return InvalidArgument("kinect: baseline_m must be in (0, 0.5] m");
  if (disparity_step_px < 0 || disparity_step_px > 1) return InvalidArgument("kinect: disparity_step_px must be 0..1");
  if (noise_k < 0 || noise_k > 0.02) return InvalidArgument("kinect: noise_k must be 0..0.02 per metre");
  if (min_depth_m <= 0 || max_depth_m <= min_depth_m) return InvalidArgument("kinect: need 0 < min_depth_m < max_depth_m");
  if (max_incidence_deg <= 0 || max_incidence_deg > 90) return InvalidArgument("kinect: max_incidence_deg must be in (0, 90]");
  if (dropout < 0 || dropout > 1 || hair_dropout < 0 || hair_dropout > 1) return InvalidArgument("kinect: dropout rates must be 0..1");
  return Status::Ok();
}

DepthImage SimulateKinectDepth(const Frame& r, double fx, const Eigen::Vector2i& off, const KinectDepthOptions& o, double unit_m,
                               std::mt19937_64& rng) {
  const int W = r.width, H = r.height;
  DepthImage out(W, H, unit_m);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double bf = o.baseline_m * fx;
  // sigma_z = k z^2 is a constant sigma in disparity: sigma_d = k * b * f.
  const double sigma_d = o.noise_k * bf;
  const double cos_max = std::cos(o.max_incidence_deg * M_PI / 180.0);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      int su = u + off.x(), sv = v + off.y();
      if (su < 0 || sv < 0 || su >= W || sv >= H) continue;
      size_t i = r.Index(su, sv);
      double z = r.z_m[i];
      if (!std::isfinite(z) || z < o.min_depth_m || z > o.max_depth_m) continue;
      bool hair = r.material[i] == Material::kHair;
      if (uni(rng) < (hair ? o.hair_dropout : o.dropout)) continue;
      if (!hair && !r.normal.empty()) {
        Eigen::Vector3d ray = Eigen::Vector3d((su - r.width / 2.0) / fx, (sv - r.height / 2.0) / fx, 1.0).normalized();
        if (std::abs(double(r.normal[i].cast<double>().dot(ray))) < cos_max) continue;
      }
      // Holes on the far side of depth edges, where the projector's pattern is shadowed or smeared.
      bool edge = false;
      for (auto [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-2, 0}, {2, 0}}) {
        int nu = su + du, nv = sv + dv;
        if (nu < 0 || nv < 0 || nu >= W || nv >= H) continue;
        double zn = r.z_m[r.Index(nu, nv)];
        if (std::isfinite(zn) && z - zn > o.edge_jump_ratio * z) { edge = true; break; }
      }
      if (edge) continue;
      double d = bf / z + sigma_d * gauss(rng);
      if (o.disparity_step_px > 0) d = std::round(d / o.disparity_step_px) * o.disparity_step_px;
      if (d <= 0) continue;
      double zq = bf / d;
      double c = std::round(zq / unit_m);
      if (c < 1 || c > 65535) continue;
      out.at(u, v) = uint16_t(c);
    }
  }
  return out;
}

std::vector<uint8_t> SimulateIrImage(const Frame& r, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 3.0);
  std::vector<uint8_t> out(size_t(r.width) * r.height, 0);
  for (size_t i = 0; i < out.size(); ++i) {
    double z = r.z_m[i];
    double level = 4;
    if (std::isfinite(z)) {
      double albedo = r.material[i] == Material::kBoard ? 0.06 + 0.79 * r.board_albedo[i] : (r.material[i] == Material::kBackdrop ? 0.3 : 0.5);
      double lamp = r.normal.empty() ? 1.0 : std::abs(r.normal[i].z());
      level = 8 + 230 * albedo * lamp * std::min(1.0, 1.0 / (z * z));
    }
    out[i] = uint8_t(std::clamp(level + gauss(rng), 0.0, 255.0));
  }
  return out;
}

ColorImage DevelopColor(const Frame& r, const ColorSensorOptions& o, std::mt19937_64& rng) {
  ColorImage img(r.width, r.height);
  std::normal_distribution<double> gauss(0.0, o.noise_counts);
  uint8_t lut[4096];
  for (int k = 0; k < 4096; ++k) lut[k] = uint8_t(std::clamp(255.0 * std::pow(k / 4095.0, 1 / 2.2) + 0.5, 0.0, 255.0));
  const size_t n = size_t(r.width) * r.height;
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      double lin = std::clamp(double(r.color[i][c]) * o.exposure, 0.0, 1.0);
      double g = lut[int(lin * 4095)] + (o.noise_counts > 0 ? gauss(rng) : 0.0);
      img.rgb[3 * i + c] = uint8_t(std::clamp(g + 0.5, 0.0, 255.0));
    }
  }
  return img;
}

}  // namespace hair::sim
