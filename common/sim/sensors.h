// Sensor models: Kinect v1 depth through quantised disparity, the IR image, Kinect RGB and the DSLR photo.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"
#include "common/sim/raster.h"

namespace hair::sim {

struct KinectDepthOptions {
  // Baseline between IR projector and IR camera, metres (Kinect v1: 7.5 cm).
  double baseline_m = 0.075;
  // Disparity quantisation step, pixels (Kinect v1: 1/8).
  double disparity_step_px = 0.125;
  // Depth noise: sigma_z = noise_k * z^2 (Khoshelham & Elberink 2012: 1.4e-3 per metre).
  double noise_k = 1.4e-3;
  // Readings outside this range are dropped, metres.
  double min_depth_m = 0.5;
  double max_depth_m = 4.0;
  // Drop pixels whose surface is seen more obliquely than this, degrees.
  double max_incidence_deg = 78.0;
  // Relative depth jump to a neighbour that makes a pixel a hole (the far side of an edge).
  double edge_jump_ratio = 0.03;
  // Random dropout per pixel and per frame on surfaces and on hair.
  double dropout = 0.01;
  double hair_dropout = 0.06;
  // Persistent holes on hair (issue 19): dark fibres absorb and scatter the projector's pattern,
  // and where they do the decoder fails in every frame. A hair pixel's pattern signal is
  // s = ir_albedo * cos(incidence)^hair_hole_incidence_exponent * (1 m / z)^hair_hole_distance_exponent,
  // with the incidence on the hair's smoothed envelope; it is a hole with probability
  // p = 1 / (1 + (s / s50)^steepness), drawn from a smooth noise field so holes come in blobs. The
  // defaults give the four stations at 1.2 m, after the temporal filter, 12..23 % holes on dark
  // brown hair, 3..11 % on blond, 24..37 % on black (the front station, which sees the top of the
  // head edge-on, has the most; KinectHairHoles.FractionsPerStationAndColour prints them).
  // s50: the signal at which half the hair pixels are holes, 0..1 (0 = no such holes).
  double hair_hole_signal_50 = 0.030;
  // Steepness of the hole probability in the signal, 0.5..8.
  double hair_hole_steepness = 2.0;
  // Fall-off of the signal with distance, 0..4. The projector's alone would be 2; 1 matches PCL's
  // five_people.pcd (a real Kinect v1), where the darkest hair at 1.8 m has 33 % holes, not the ~60 % of 2.
  double hair_hole_distance_exponent = 1.0;
  // Power of cos(incidence) in the signal, 0..4: how much a fibre seen edge-on loses the pattern.
  // A fibre scatters the pattern all around, so the hair envelope's slope matters less than a
  // surface's would (1).
  double hair_hole_incidence_exponent = 0.5;
  // Smoothing of the noise field, IR pixels (sigma of a Gaussian, 0.5..20): holes are blobs about 2x this across.
  double hair_hole_blob_px = 1.5;
  // Seed of the noise field; one field per device, the same for every frame.
  uint64_t hair_hole_seed = 19;
  Status Validate() const;
};

// The near-infrared (830 nm) albedo the Kinect sees on hair of a given visible linear RGB albedo:
// a cuticle reflection of 0.04 plus the luminance Y (melanin absorbs less in the infrared, so
// this is a lower bound for light hair). Dark brown (0.10, 0.06, 0.035) gives 0.107, blond
// (0.45, 0.32, 0.18) 0.378.
double HairIrAlbedo(const Eigen::Vector3d& linear_rgb);

// What does not change from frame to frame of a still scene: per depth pixel the true depth, or 0
// where range, incidence, a depth edge or a persistent hair hole rule it out, and whether it sees hair.
struct KinectStatic {
  int width = 0, height = 0;
  double bf = 0;  // baseline times focal length, metre-pixels
  std::vector<float> z_m;
  std::vector<uint8_t> hair;
  // Hair pixels (depth geometry) lost to the persistent hair holes; 1 = a hole.
  std::vector<uint8_t> hair_hole;
};
// hair_ir_albedo: HairIrAlbedo of the scene's hair (only read where the render sees hair).
KinectStatic PrepareKinectDepth(const Frame& ir_render, double ir_fx, const Eigen::Vector2i& ir_to_depth_offset_px, const KinectDepthOptions& options,
                                double hair_ir_albedo);
// One noisy frame from the static part: dropout, disparity noise and quantisation.
DepthImage SimulateKinectDepth(const KinectStatic& prepared, const KinectDepthOptions& options, double unit_m, std::mt19937_64& rng);

// One noisy Kinect depth frame (counts of unit_m) from a noise-free render in the IR camera's geometry.
// The render must carry normals. The frame is moved by the IR-to-depth offset: depth pixel (u, v)
// holds what IR pixel (u + offset.x, v + offset.y) saw.
DepthImage SimulateKinectDepth(const Frame& ir_render, double ir_fx, const Eigen::Vector2i& ir_to_depth_offset_px, const KinectDepthOptions& options,
                               double hair_ir_albedo, double unit_m, std::mt19937_64& rng);

// The IR camera's image with the projector covered: the board's pattern under an on-axis lamp.
std::vector<uint8_t> SimulateIrImage(const Frame& ir_render, std::mt19937_64& rng);

struct ColorSensorOptions {
  // Gaussian sensor noise, in 8-bit counts.
  double noise_counts = 2.0;
  // Exposure multiplier before the sRGB-like gamma, (0, 16].
  double exposure = 1.6;
  Status Validate() const;
};
// Linear render to an 8-bit gamma-encoded RGB image with sensor noise (the Kinect RGB camera).
ColorImage DevelopColor(const Frame& render, const ColorSensorOptions& options, std::mt19937_64& rng);

// The DSLR (a Canon 500D class APS-C body, 4.7 um pixels, behind a 20 mm lens): lens blur at the
// set aperture, white balance, and sensor noise by ISO.
struct DslrSensorOptions {
  // Exposure multiplier on the linear render before the sensor, (0, 16]; under the studio's key
  // light 1.0 keeps skin and white paper below clipping.
  double exposure = 1.0;
  // Lens: focal length, millimetres (1..1000); f-number (1..64); focus distance along the optical axis, metres (> focal length).
  double focal_length_mm = 20.0;
  double f_number = 8.0;
  // The near surface of the hair; the head's centre is 1.2 m from the camera.
  double focus_distance_m = 1.1;
  // Sensor pixel pitch, micrometres (0.5..20).
  double pixel_pitch_um = 4.69;
  // Blur of the lens and the anti-alias filter in focus (their MTF), Gaussian sigma in pixels, 0..5.
  double in_focus_sigma_px = 0.6;
  // ISO speed, 50..25600: shot and read noise scale with it.
  double iso = 200;
  // Electrons at the saturation level at ISO 100 (full well), 1e3..1e6; at ISO i it is this * 100 / i.
  double full_well_e = 20000;
  // Read noise, electrons RMS at the sensor, 0..100 (in output units it grows with ISO).
  double read_noise_e = 8.0;
  // Colour temperature of the studio lights, kelvin (1700..12000), and the temperature the camera's
  // white balance corrects for (its auto-WB estimate). The render is under white (6504 K) light;
  // the lights tint it and the white balance takes the tint out, leaving a cast where the two differ.
  // Default: tungsten-ish modelling lights that auto-WB under-corrects, a slight warm cast.
  double light_temperature_k = 3200;
  double white_balance_k = 3400;
  Status Validate() const;
};
// Per-channel gains that a white balance set for white_balance_k applies to light of
// light_temperature_k (linear sRGB, green = 1): (1, 1, 1) when the two are equal.
Eigen::Vector3d WhiteBalanceCast(double light_temperature_k, double white_balance_k);
// Linear render to the DSLR's 8-bit gamma-encoded image. Uses the render's colour and z_m (for the
// circle of confusion; without z_m everything is in focus); shaded hair, which writes no depth,
// is taken as in focus where it covers a pixel (hair_alpha).
ColorImage DevelopDslr(const Frame& render, const DslrSensorOptions& options, std::mt19937_64& rng);

}  // namespace hair::sim
