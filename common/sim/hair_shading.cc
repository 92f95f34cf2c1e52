#include "common/sim/hair_shading.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace hair::sim {
namespace {

constexpr float kDeg = float(M_PI / 180);

Status CheckRange(const char* name, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi))
    return InvalidArgument(std::string("Marschner hair shading: ") + name + " must be " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                           std::to_string(v));
  return {};
}

// asin and acos to about 7e-5 rad (Abramowitz & Stegun 4.4.45), for the per-point shading.
inline float FastAcos(float x) {
  const float ax = std::abs(x);
  const float r = std::sqrt(std::max(0.f, 1 - ax)) * (1.5707288f + ax * (-0.2121144f + ax * (0.0742610f - 0.0187293f * ax)));
  return x >= 0 ? r : float(M_PI) - r;
}
inline float FastAsin(float x) { return float(M_PI / 2) - FastAcos(x); }

}  // namespace

Status MarschnerOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(CheckRange("cuticle_tilt_deg", cuticle_tilt_deg, 0, 10));
  HAIR_RETURN_IF_ERROR(CheckRange("r_width_deg", r_width_deg, 1, 30));
  HAIR_RETURN_IF_ERROR(CheckRange("tt_azimuth_width_deg", tt_azimuth_width_deg, 5, 90));
  HAIR_RETURN_IF_ERROR(CheckRange("r_gain", r_gain, 0, 100));
  HAIR_RETURN_IF_ERROR(CheckRange("tt_gain", tt_gain, 0, 100));
  HAIR_RETURN_IF_ERROR(CheckRange("trt_gain", trt_gain, 0, 100));
  HAIR_RETURN_IF_ERROR(CheckRange("diffuse_gain", diffuse_gain, 0, 100));
  return CheckRange("azimuthal_roughness", azimuthal_roughness, 0.1, 1.0);
}

Eigen::Vector3f HairAbsorption(const Eigen::Vector3f& albedo, double bn) {
  // Chiang, Bitterli, Tappan, Burley 2016, "A practical and controllable hair and fur model", eq. 9.
  const double den = 5.969 - 0.215 * bn + 2.532 * bn * bn - 10.73 * std::pow(bn, 3) + 5.574 * std::pow(bn, 4) + 0.245 * std::pow(bn, 5);
  Eigen::Vector3f s;
  for (int c = 0; c < 3; ++c) {
    double l = std::log(std::clamp(double(albedo[c]), 1e-3, 0.999)) / den;
    s[c] = float(l * l);
  }
  return s;
}

MarschnerParams::MarschnerParams(const MarschnerOptions& o) {
  const float a = float(o.cuticle_tilt_deg) * kDeg, b = float(o.r_width_deg) * kDeg;
  shift_r = -2 * a;
  shift_tt = a;
  shift_trt = 3 * a;
  inv2var_r = 1 / (2 * b * b);
  inv2var_tt = 1 / (2 * 0.25f * b * b);
  inv2var_trt = 1 / (2 * 4 * b * b);
  const float g = float(o.tt_azimuth_width_deg) * kDeg;
  inv2var_phi_tt = 1 / (2 * g * g);
  r_gain = float(o.r_gain);
  tt_gain = float(o.tt_gain);
  trt_gain = float(o.trt_gain);
  diffuse_gain = float(o.diffuse_gain);
}

FibreColor MakeFibreColor(const Eigen::Vector3f& albedo, double azimuthal_roughness) {
  FibreColor c;
  c.albedo = albedo;
  const Eigen::Vector3f sigma_a = HairAbsorption(albedo, azimuthal_roughness);
  c.tt = (-2 * sigma_a).array().exp().matrix();
  c.trt = c.tt.cwiseProduct(c.tt);
  return c;
}

FibreLobes ShadeFibre(const MarschnerParams& p, const Eigen::Vector3f& t, const Eigen::Vector3f& l, const Eigen::Vector3f& v,
                      const FibreColor& color) {
  FibreLobes out;
  const float sin_i = std::clamp(t.dot(l), -1.f, 1.f), sin_r = std::clamp(t.dot(v), -1.f, 1.f);
  const float cos_i = std::sqrt(std::max(0.f, 1 - sin_i * sin_i));
  out.diffuse = p.diffuse_gain * cos_i * color.albedo;
  if (cos_i <= 0) return out;
  const float theta_h = 0.5f * (FastAsin(sin_i) + FastAsin(sin_r));
  // Azimuth between the light and the view projected on the fibre's normal plane.
  const Eigen::Vector3f lp = l - sin_i * t, vp = v - sin_r * t;
  const float n2 = lp.squaredNorm() * vp.squaredNorm();
  const float cos_phi = n2 > 1e-12f ? std::clamp(lp.dot(vp) / std::sqrt(n2), -1.f, 1.f) : 1.f;
  // Simplified azimuthal terms (a departure from Marschner's exact N_p, for speed): R and TRT follow
  // the mirror-like cos(phi/2) of a smooth cylinder; TT is a Gaussian about forward scattering, phi = pi.
  const float cos_half_phi = std::sqrt(std::max(0.f, 0.5f * (1 + cos_phi)));
  auto m = [&](float shift, float inv2var) {
    float x = theta_h - shift;
    return std::exp(-x * x * inv2var);
  };
  out.r = Eigen::Vector3f::Constant(p.r_gain * cos_i * m(p.shift_r, p.inv2var_r) * cos_half_phi);
  out.trt = (p.trt_gain * cos_i * m(p.shift_trt, p.inv2var_trt) * cos_half_phi) * color.trt;
  // TT only where the light is behind the fibre (phi past 90 degrees).
  if (cos_phi < 0) {
    const float phi_from_back = float(M_PI) - FastAcos(cos_phi);
    out.tt = (p.tt_gain * cos_i * m(p.shift_tt, p.inv2var_tt) * std::exp(-phi_from_back * phi_from_back * p.inv2var_phi_tt)) * color.tt;
  }
  return out;
}

}  // namespace hair::sim
