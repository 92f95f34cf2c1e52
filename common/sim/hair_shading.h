// Hair fibre shading for the simulator's photos: a Marschner-style model (Marschner et al. 2003, "Light
// scattering from human hair fibers") with three longitudinal lobes R, TT and TRT, simplified azimuthal
// terms, absorption from the strand's albedo, and a diffuse term for multiple scattering.
#pragma once

#include <Eigen/Core>

#include "common/core/status.h"

namespace hair::sim {

// Which fibre model DrawStrandsShaded uses. kKajiyaKay is the original renderer (one Kajiya-Kay
// highlight, no shadow maps, a global depth sort), kept as the baseline.
enum class HairShading { kKajiyaKay, kMarschner };

// Angles follow Marschner: theta is a direction's angle to the fibre's normal plane, positive towards
// the tip; phi the azimuth between light and view about the fibre (0: same side, 180: light behind).
struct MarschnerOptions {
  // Cuticle scale tilt alpha, degrees, 0..10. R peaks at theta_h = -2 alpha (towards the root), TT at
  // +alpha, TRT at +3 alpha (towards the tip).
  double cuticle_tilt_deg = 3.0;
  // Longitudinal width (Gaussian sigma) of R, degrees, 1..30; TT is half as wide, TRT twice.
  double r_width_deg = 7.0;
  // Azimuthal width (Gaussian sigma) of TT about phi = 180 degrees, degrees, 5..90.
  double tt_azimuth_width_deg = 28.0;
  // Peak radiance of each lobe per unit light intensity, before absorption, >= 0. R is the
  // Fresnel-weighted surface reflection; TT and TRT pass once and twice through the fibre.
  double r_gain = 0.30;
  double tt_gain = 0.60;
  double trt_gain = 0.25;
  // Diffuse (multiple-scattering) radiance per unit albedo and light intensity, >= 0: keeps dark hair
  // from rendering black and gives light hair its body colour.
  double diffuse_gain = 0.50;
  // Azimuthal roughness beta_n of the albedo-to-absorption mapping (Chiang et al. 2016, eq. 9), 0.1..1.
  double azimuthal_roughness = 0.3;
  Status Validate() const;
};

// Absorption coefficient sigma_a per fibre radius, per linear RGB channel, that gives a fibre of this
// albedo (each channel clamped to 0.001..0.999), by Chiang et al. 2016 eq. 9.
Eigen::Vector3f HairAbsorption(const Eigen::Vector3f& albedo, double azimuthal_roughness);

// A fibre's colour terms: its albedo and the share of light that TT and TRT keep through the fibre,
// exp(-sigma_a * path) with the paths at normal incidence (2 and 4 radii; the growth of the path with
// theta_d is left out, it is under 30 % at the angles the lobes cover).
struct FibreColor {
  Eigen::Vector3f albedo = Eigen::Vector3f::Constant(0.5f);
  Eigen::Vector3f tt = Eigen::Vector3f::Ones();
  Eigen::Vector3f trt = Eigen::Vector3f::Ones();
};
FibreColor MakeFibreColor(const Eigen::Vector3f& albedo, double azimuthal_roughness);

// The four terms of one fibre under one light, linear RGB per unit light intensity (cos theta_i
// included). R is white; TT and TRT carry the fibre's colour through exp(-sigma_a * path).
struct FibreLobes {
  Eigen::Vector3f r = Eigen::Vector3f::Zero();
  Eigen::Vector3f tt = Eigen::Vector3f::Zero();
  Eigen::Vector3f trt = Eigen::Vector3f::Zero();
  Eigen::Vector3f diffuse = Eigen::Vector3f::Zero();
  Eigen::Vector3f Sum() const { return r + tt + trt + diffuse; }
};

// Precomputed constants of MarschnerOptions for the per-vertex evaluation.
struct MarschnerParams {
  float shift_r, shift_tt, shift_trt;        // radians
  float inv2var_r, inv2var_tt, inv2var_trt;  // 1 / (2 beta^2)
  float inv2var_phi_tt;                      // 1 / (2 gamma_tt^2)
  float r_gain, tt_gain, trt_gain, diffuse_gain;
  explicit MarschnerParams(const MarschnerOptions& o);
};

// tangent: unit, root to tip; to_light and to_view: unit directions from the fibre.
FibreLobes ShadeFibre(const MarschnerParams& p, const Eigen::Vector3f& tangent, const Eigen::Vector3f& to_light, const Eigen::Vector3f& to_view,
                      const FibreColor& color);

}  // namespace hair::sim
