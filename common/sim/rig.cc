#include "common/sim/rig.h"

#include "common/core/units.h"

#include <cmath>
#include <random>

namespace hair::sim {

Status RigOptions::Validate() const {
  if (num_stations < 1 || num_stations > 8) return InvalidArgument("rig: num_stations must be 1..8, got " + std::to_string(num_stations));
  if (radius_m < 0.5 || radius_m > 4.0) return InvalidArgument("rig: radius_m must be 0.5..4.0 m (Kinect range), got " + std::to_string(radius_m));
  if (rotation_sigma_deg < 0 || rotation_sigma_deg > 10) return InvalidArgument("rig: rotation_sigma_deg must be 0..10");
  if (translation_sigma_m < 0 || translation_sigma_m > 0.2) return InvalidArgument("rig: translation_sigma_m must be 0..0.2 m");
  if (focal_spread < 0 || focal_spread > 0.1) return InvalidArgument("rig: focal_spread must be 0..0.1");
  if (!(radius_jitter_m >= 0 && radius_jitter_m <= 0.3))
    return InvalidArgument("rig: radius_jitter_m must be 0..0.3 m, got " + std::to_string(radius_jitter_m));
  if (radius_m - radius_jitter_m < 0.5) return InvalidArgument("rig: radius_m - radius_jitter_m must stay >= 0.5 m (Kinect range)");
  if (!(height_jitter_m >= 0 && height_jitter_m <= 0.3))
    return InvalidArgument("rig: height_jitter_m must be 0..0.3 m, got " + std::to_string(height_jitter_m));
  if (!(angle_jitter_deg >= 0 && angle_jitter_deg <= 20))
    return InvalidArgument("rig: angle_jitter_deg must be 0..20 degrees (neighbours must still share a board), got " +
                           std::to_string(angle_jitter_deg));
  return Status::Ok();
}

Intrinsics NominalIrIntrinsics() {
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 580.0;
  k.cx = 314.5;
  k.cy = 235.5;
  return k;
}

Intrinsics NominalRgbIntrinsics() {
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 525.0;
  k.cx = 319.5;
  k.cy = 239.5;
  k.distortion = {0.04, -0.09, 0.0, 0.0, 0.0};
  return k;
}

Intrinsics NominalDslrIntrinsics() {
  // Canon 500D class: 22.3 mm sensor over 4752 px is 4.69 um pixels; a 20 mm lens gives f = 4264 px.
  Intrinsics k;
  k.width = 4752;
  k.height = 3168;
  k.fx = k.fy = 4264.0;
  k.cx = 2375.5;
  k.cy = 1583.5;
  k.distortion = {-0.06, 0.03, 0.0, 0.0, 0.0};
  return k;
}

Eigen::Vector2d NominalIrToDepthOffsetPx() { return {5.0, 4.0}; }

namespace {

Eigen::Matrix3d SmallRotation(std::mt19937_64& rng, double sigma_deg) {
  std::normal_distribution<double> n(0.0, DegToRad(sigma_deg));
  Eigen::Vector3d w(n(rng), n(rng), n(rng));
  double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

Intrinsics Perturb(Intrinsics k, std::mt19937_64& rng, double spread, double pp_sigma_px) {
  std::normal_distribution<double> n(0.0, 1.0);
  double s = 1.0 + spread * n(rng);
  k.fx *= s;
  k.fy *= s * (1.0 + 0.1 * spread * n(rng));
  k.cx += pp_sigma_px * n(rng);
  k.cy += pp_sigma_px * n(rng);
  return k;
}

}  // namespace

Result<SimRig> MakeRig(const RigOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n(0.0, 1.0);
  // The geometry draws come from a stream of their own, so the perturbations and intrinsics of a
  // seed are the same whatever the jitter.
  std::mt19937_64 geometry_rng(o.seed ^ 0x9E3779B97F4A7C15ull);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  double first_dtheta = 0;
  SimRig rig;
  rig.truth.source = "hair-sim truth (rig seed " + std::to_string(o.seed) + ")";
  for (int i = 0; i < o.num_stations; ++i) {
    StationCalibration f;
    f.station_id = i + 1;
    f.ir = NominalIrIntrinsics();
    f.ir_to_depth_offset_px = NominalIrToDepthOffsetPx();
    f.depth = f.ir;
    f.depth.cx -= f.ir_to_depth_offset_px.x();
    f.depth.cy -= f.ir_to_depth_offset_px.y();
    f.rgb = NominalRgbIntrinsics();
    f.dslr = NominalDslrIntrinsics();
    // RGB camera 2.5 cm beside the depth camera; DSLR 12 cm above the RGB camera, toed in to the head.
    f.rgb_from_depth = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.025, 0, 0));
    const double radius = o.radius_m + o.radius_jitter_m * jitter(geometry_rng);
    const double height = o.height_m + o.height_jitter_m * jitter(geometry_rng);
    // Each station turns by up to half the jitter; measured from station 1, which fixes the rig
    // frame, every gap between neighbours stays within the jitter of 360 / n degrees.
    const double dtheta = 0.5 * DegToRad(o.angle_jitter_deg) * jitter(geometry_rng);
    if (i == 0) first_dtheta = dtheta;
    double tilt = std::atan2(0.12, radius);
    Eigen::Matrix3d toe_in(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()));
    f.dslr_from_rgb = RigidTransform(toe_in, toe_in * Eigen::Vector3d(0.0, 0.12, 0.0));

    const double theta = 2.0 * M_PI * i / o.num_stations + dtheta - first_dtheta;
    Eigen::Vector3d c(radius * std::sin(theta), height, radius * std::cos(theta));
    Eigen::Vector3d z = (-c).normalized();
    Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized() * -1.0;
    Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d r;
    r.col(0) = x;
    r.col(1) = y;
    r.col(2) = z;
    f.rig_from_station = RigidTransform(r, c);
    rig.factory.push_back(f);

    StationCalibration t = f;
    t.ir = Perturb(f.ir, rng, o.focal_spread, 2.0);
    t.depth = t.ir;
    t.depth.cx -= t.ir_to_depth_offset_px.x();
    t.depth.cy -= t.ir_to_depth_offset_px.y();
    t.rgb = Perturb(f.rgb, rng, o.focal_spread, 2.0);
    t.dslr = Perturb(f.dslr, rng, o.focal_spread, 8.0);
    t.rgb_from_depth = RigidTransform(SmallRotation(rng, 0.3), f.rgb_from_depth.translation + 0.002 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
    t.dslr_from_rgb =
        RigidTransform(SmallRotation(rng, 0.5) * f.dslr_from_rgb.R(), f.dslr_from_rgb.translation + 0.005 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
    Eigen::Vector3d dt(n(rng), n(rng), n(rng));
    t.rig_from_station = RigidTransform(SmallRotation(rng, o.rotation_sigma_deg) * r, c + o.translation_sigma_m * dt);
    rig.truth.stations.push_back(t);
  }
  return rig;
}

RigidTransform DepthFromRig(const StationCalibration& s) { return s.rig_from_station.Inverse(); }
RigidTransform RgbFromRig(const StationCalibration& s) { return s.rgb_from_depth * DepthFromRig(s); }
RigidTransform DslrFromRig(const StationCalibration& s) { return s.dslr_from_rgb * RgbFromRig(s); }

}  // namespace hair::sim
