// Issue 13 stages 2, 3 and 5 on simulated sessions (hair-sim + hair-fuse output): per view the
// 3D hair points of the true DSLR hair mask (Table 3), the skull's centre and radius error for the
// thesis's sphere and the robust fits, and a lifting check: the true strand points visible from
// each DSLR, projected into it and lifted back from the station's fused cloud, against where they
// are (median and p90 distance, fallback share, Tables 4 and 6), projective beside the thesis's
// 640x480 mapping, with timings.
//
//   hair_lift_bench --data DIR [--data ...] [--rig RIG.yaml] [--strand-stride N]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/core/stopwatch.h"
#include "common/geometry/camera.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/sim/head.h"
#include "server/eval/skull_error.h"
#include "server/hair/lifting.h"
#include "server/hair/skull.h"

namespace fs = std::filesystem;
using namespace hair;
using namespace hair::strands;

namespace {

template <typename T>
T OrDie(Result<T> r, const std::string& what) {
  if (!r.ok()) {
    std::fprintf(stderr, "%s: %s\n", what.c_str(), r.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

double Pct(std::vector<double> v, double f) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, size_t(f * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

Mask ReadMask(const fs::path& p) {
  std::vector<uint8_t> bytes = OrDie(ReadFileBytes(p), p.string());
  Mask m;
  m.data = OrDie(DecodeGrayPng(bytes, &m.width, &m.height), p.string());
  return m;
}

// The truth's head: scene.json's head ellipsoid, or for sessions rendered before hair-sim wrote
// it, the same ellipsoid recomputed from the head mesh the scene names.
eval::TruthHead TruthHeadOf(const nlohmann::json& scene, std::string* source) {
  eval::TruthHead t;
  if (scene.contains("head_centre_m")) {
    for (int i = 0; i < 3; ++i) {
      t.centre_m[i] = scene["head_centre_m"][i].get<double>();
      t.semi_axes_m[i] = scene["head_semi_axes_m"][i].get<double>();
    }
    *source = "scene.json";
    return t;
  }
  sim::HeadOptions ho;
  if (scene.contains("head") && scene["head"].get<std::string>() != "ellipsoid") ho.mesh_path = scene["head"].get<std::string>();
  sim::Head h = OrDie(sim::MakeHead(ho), "head");
  t.centre_m = h.centre_m;
  t.semi_axes_m = h.semi_axes_m;
  *source = "MakeHead(" + ho.mesh_path.string() + ")";
  return t;
}

struct TrueView {
  std::vector<Strand2d> strands;
  std::vector<std::vector<Eigen::Vector3f>> truth;  // per 2D strand its true 3D points
};

// The runs of a station's visible true strand points, projected into its DSLR.
TrueView VisibleTruth(const StationCalibration& s, const std::vector<Strand>& strands, const nlohmann::json& bits, int stride) {
  TrueView v;
  const RigidTransform dslr_from_rig = s.dslr_from_rgb * s.rgb_from_depth * s.rig_from_station.Inverse();
  for (size_t i = 0; i < strands.size(); i += size_t(stride)) {
    const std::string& b = bits[i].get_ref<const std::string&>();
    Strand2d cur;
    std::vector<Eigen::Vector3f> cur_t;
    auto flush = [&]() {
      if (cur.points.size() >= 2) {
        v.strands.push_back(std::move(cur));
        v.truth.push_back(std::move(cur_t));
      }
      cur = Strand2d();
      cur_t.clear();
    };
    for (size_t k = 0; k < strands[i].points.size() && k < b.size(); ++k) {
      if (b[k] != '1') {
        flush();
        continue;
      }
      const auto& p = strands[i].points[k];
      const Eigen::Vector3d pr(p[0], p[1], p[2]);
      std::optional<Eigen::Vector2d> px = Project(s.dslr, dslr_from_rig * pr);
      if (!px || px->x() < 0 || px->y() < 0 || px->x() > s.dslr.width - 1 || px->y() > s.dslr.height - 1) {
        flush();
        continue;
      }
      cur.points.push_back(*px);
      cur_t.push_back(pr.cast<float>());
    }
    flush();
  }
  return v;
}

struct CheckFigures {
  double direct_median_mm = 0, direct_p90_mm = 0, fallback_median_mm = 0, fallback_p90_mm = 0;
  double median_mm = 0, p90_mm = 0, fallback_share = 0, lifted_share = 0, map_s = 0, lift_s = 0;
  LiftSummary summary;
};

CheckFigures Check(const LiftOptions& o, const StationCalibration& s, const std::vector<Eigen::Vector3f>& cloud, const TrueView& v) {
  CheckFigures f;
  Stopwatch w;
  DslrPointMap map = OrDie(DslrPointMap::Build(o.map, s, cloud), "map");
  f.map_s = w.ElapsedS();
  Stopwatch w2;
  LiftResult r = OrDie(LiftStrands(o, map, s.station_id, v.strands), "lift");
  f.lift_s = w2.ElapsedS();
  std::vector<double> d, dd, df;
  size_t fb = 0, pts = 0, truth_points = 0;
  for (const auto& t : v.truth) truth_points += t.size();
  for (size_t k = 0; k < r.strands.size(); ++k)
    for (size_t i = 0; i < r.strands[k].points.size(); ++i) {
      const auto& p = r.strands[k].points[i];
      const Eigen::Vector3f& t = v.truth[size_t(r.source_strand[k])][size_t(std::lround(r.source_index[k][i]))];
      d.push_back((Eigen::Vector3f(p[0], p[1], p[2]) - t).norm() * 1e3);
      fb += r.fallback[k][i];
      (r.fallback[k][i] ? df : dd).push_back(d.back());
      ++pts;
    }
  f.median_mm = Pct(d, 0.5);
  f.p90_mm = Pct(d, 0.9);
  f.direct_median_mm = Pct(dd, 0.5);
  f.direct_p90_mm = Pct(dd, 0.9);
  f.fallback_median_mm = Pct(df, 0.5);
  f.fallback_p90_mm = Pct(df, 0.9);
  f.fallback_share = pts ? double(fb) / double(pts) : 0;
  f.lifted_share = truth_points ? double(pts) / double(truth_points) : 0;
  f.summary = r.summary;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Issue 13 stages 2, 3, 5 (hair points, skull, lifting) on simulated sessions"};
  std::vector<std::string> data;
  std::string rig_path;
  int stride = 1;
  SkullOptions skull_options;
  bool skip_lift = false;
  std::string surface = "median";
  bool without_reference = false;
  double window_factor = LiftOptions().surface_window_factor;
  double window_px = 0, layer_band_m = LiftOptions().layer_band_m;
  app.add_option("--data", data, "a hair-sim output folder with fused/ (hair-fuse) beside sessions/ and truth/")->required();
  app.add_option("--rig", rig_path, "rig calibration (default: DATA/truth/rig.yaml)");
  app.add_option("--strand-stride", stride, "check every N-th true strand")->check(CLI::PositiveNumber);
  app.add_option("--surface-min-elevation", skull_options.surface_min_elevation_deg, "SkullOptions.surface_min_elevation_deg");
  app.add_option("--envelope-min-elevation", skull_options.envelope_min_elevation_deg, "SkullOptions.envelope_min_elevation_deg");
  app.add_option("--envelope-percentile", skull_options.envelope_percentile, "SkullOptions.envelope_percentile");
  app.add_flag("--skip-lift", skip_lift, "only Table 3 and the skull");
  app.add_option("--ellipsoid-tie-yz", skull_options.ellipsoid_tie_yz, "SkullOptions.ellipsoid_tie_yz");
  app.add_option("--ellipsoid-own-directions", skull_options.ellipsoid_own_directions, "SkullOptions.ellipsoid_own_directions");
  app.add_option("--surface", surface, "LiftOptions.surface: plane, median, nearest");
  app.add_option("--window", window_px, "LiftOptions.surface_window_px");
  app.add_option("--window-factor", window_factor, "LiftOptions.surface_window_factor");
  app.add_option("--layer-band", layer_band_m, "LiftOptions.layer_band_m");
  app.add_flag("--fallback-without-reference", without_reference, "LiftOptions.fallback_without_reference");
  CLI11_PARSE(app, argc, argv);

  for (const std::string& dir_s : data) {
    const fs::path dir(dir_s);
    const RigCalibration rig = OrDie(ReadRigCalibration(rig_path.empty() ? dir / "truth/rig.yaml" : fs::path(rig_path)), "rig");
    fs::path truth;
    for (const auto& e : fs::directory_iterator(dir / "truth"))
      if (e.is_directory()) truth = e.path();
    const nlohmann::json scene = nlohmann::json::parse(OrDie(ReadFileText(truth / "scene.json"), "scene.json"));
    std::printf("\n== %s (%s, style %s, %s strands)\n", dir.string().c_str(), truth.filename().c_str(), scene.value("style", "?").c_str(),
                scene.contains("strands") ? std::to_string(scene["strands"].get<long>()).c_str() : "?");
    Stopwatch wread;
    const std::vector<Strand> true_strands = OrDie(ReadHairFile(truth / "strands.hair"), "strands.hair").ToStrands();
    const nlohmann::json vis = nlohmann::json::parse(OrDie(ReadFileText(truth / "visibility.json"), "visibility.json"));
    const PlyData fused = OrDie(ReadPly(dir / "fused/fused.ply"), "fused.ply");
    std::printf("read truth and fused cloud in %.1f s\n", wread.ElapsedS());

    // Stage 2: Table 3.
    std::printf("\nTable 3 (true DSLR hair masks; projective map)\n%-8s %12s %12s %14s %12s %10s %8s\n", "view", "hair px", "hair pts",
                "640 cells pt/px", "cloud pts", "visible", "time s");
    std::vector<Eigen::Vector3f> hair_all;
    std::vector<std::vector<Eigen::Vector3f>> clouds(rig.stations.size());
    std::vector<Mask> masks(rig.stations.size());
    std::vector<std::vector<Eigen::Vector3f>> hair_clouds(rig.stations.size());
    for (size_t si = 0; si < rig.stations.size(); ++si) {
      const StationCalibration& s = rig.stations[si];
      const std::string sd = "station-" + std::to_string(s.station_id);
      clouds[si] = OrDie(ReadPly(dir / "fused" / (sd + ".ply")), sd + ".ply").cloud.points;
      masks[si] = ReadMask(truth / sd / "hair_mask_dslr.png");
      HairPointsResult h = OrDie(ExtractHairPoints(HairPointsOptions(), s, clouds[si], masks[si]), sd + " hair points");
      const HairPointsSummary& t = h.summary;
      std::printf("%-8s %12zu %12zu %7zu/%-7zu %12zu %10zu %8.2f\n", sd.c_str(), t.hair_pixels, t.hair_points, t.hair_cells_640_with_point,
                  t.hair_cells_640, t.cloud_points, t.visible_points, t.time_s);
      hair_all.insert(hair_all.end(), h.points_rig.begin(), h.points_rig.end());
      hair_clouds[si] = h.points_rig;
    }

    // Stage 3: bare head surface = fused points some DSLR sees outside every hair mask.
    std::vector<uint8_t> in_hair(fused.cloud.size(), 0), seen(fused.cloud.size(), 0);
    for (size_t si = 0; si < rig.stations.size(); ++si) {
      DslrPointMap m = OrDie(DslrPointMap::Build(DslrPointMapOptions(), rig.stations[si], fused.cloud.points), "fused map");
      const Mask& mk = masks[si];
      for (size_t i = 0; i < fused.cloud.size(); ++i) {
        if (!m.visible(i)) continue;
        seen[i] = 1;
        const auto& px = m.pixel(i);
        const int x = std::clamp(int(std::lround(px.x())), 0, mk.width - 1), y = std::clamp(int(std::lround(px.y())), 0, mk.height - 1);
        if (mk.at(x, y)) in_hair[i] = 1;
      }
    }
    Stopwatch wskull;
    SkullResult pre = OrDie(EstimateSkull(skull_options, hair_all, {}), "skull (hair only)");
    std::vector<Eigen::Vector3f> bare;
    for (size_t i = 0; i < fused.cloud.size(); ++i)
      if (seen[i] && !in_hair[i] && (fused.cloud.points[i].cast<double>() - pre.thesis.centre_m).norm() < 0.25) bare.push_back(fused.cloud.points[i]);
    const double t_pre = wskull.ElapsedS();
    Stopwatch wskull2;
    SkullResult sk = OrDie(EstimateSkull(skull_options, hair_all, bare), "skull");
    const double t_sk = wskull2.ElapsedS();
    std::string truth_src;
    const eval::TruthHead th = TruthHeadOf(scene, &truth_src);
    std::printf("\nSkull (truth: centre (%.1f, %.1f, %.1f) mm, semi-axes (%.1f, %.1f, %.1f) mm, radius %.1f mm, from %s)\n", th.centre_m.x() * 1e3,
                th.centre_m.y() * 1e3, th.centre_m.z() * 1e3, th.semi_axes_m.x() * 1e3, th.semi_axes_m.y() * 1e3, th.semi_axes_m.z() * 1e3,
                th.radius_m() * 1e3, truth_src.c_str());
    auto print_sphere = [&](const char* name, const Sphere& s) {
      const eval::SkullError e = eval::CompareSkullSphere(s.centre_m, s.radius_m, th);
      std::printf("  %-28s centre (%6.1f, %6.1f, %6.1f) mm  r %5.1f mm | centre error %5.1f mm (%+.1f, %+.1f, %+.1f), radius error %+5.1f mm\n", name,
                  s.centre_m.x() * 1e3, s.centre_m.y() * 1e3, s.centre_m.z() * 1e3, s.radius_m * 1e3, e.centre_error_m * 1e3,
                  e.centre_offset_m.x() * 1e3, e.centre_offset_m.y() * 1e3, e.centre_offset_m.z() * 1e3, e.radius_error_m * 1e3);
    };
    print_sphere("thesis (4.1)-(4.4)", sk.thesis);
    print_sphere("robust sphere, hair only", pre.robust);
    print_sphere("robust sphere, hair + bare", sk.robust);
    for (const auto* r : {&pre, &sk})
      if (r->ellipsoid) {
        const eval::SkullError e = eval::CompareSkullEllipsoid(r->ellipsoid->centre_m, r->ellipsoid->semi_axes_m, th);
        std::printf(
            "  %-28s centre (%6.1f, %6.1f, %6.1f) mm  axes (%.1f, %.1f, %.1f) mm | centre error %5.1f mm, axes error (%+.1f, %+.1f, %+.1f) mm\n",
            r == &pre ? "ellipsoid, hair only" : "ellipsoid, hair + bare", r->ellipsoid->centre_m.x() * 1e3, r->ellipsoid->centre_m.y() * 1e3,
            r->ellipsoid->centre_m.z() * 1e3, r->ellipsoid->semi_axes_m.x() * 1e3, r->ellipsoid->semi_axes_m.y() * 1e3,
            r->ellipsoid->semi_axes_m.z() * 1e3, e.centre_error_m * 1e3, e.axes_error_m.x() * 1e3, e.axes_error_m.y() * 1e3,
            e.axes_error_m.z() * 1e3);
      }
    std::printf("  %zu hair points, %zu bare-surface points; %s\n  %s\n  fit times %.2f s (hair only), %.2f s (hair + bare)\n", hair_all.size(),
                bare.size(), pre.summary.BriefReport().c_str(), sk.summary.BriefReport().c_str(), t_pre, t_sk);

    if (skip_lift) continue;
    // Stage 5: the lifting check, Tables 4 and 6.
    std::printf("\nLifting check: true visible strand points projected into each DSLR and lifted back (every %d strand(s), no resampling)\n", stride);
    std::printf("%-9s %-10s %-8s %15s %15s %7s %8s %7s %8s %15s %15s %6s %6s\n", "view", "mapping", "cloud", "2D str/pts", "3D str/pts", "lifted",
                "median", "p90 mm", "fallback", "direct med/p90", "fallbk med/p90", "map s", "lift s");
    for (size_t si = 0; si < rig.stations.size(); ++si) {
      const StationCalibration& s = rig.stations[si];
      const std::string sd = "station-" + std::to_string(s.station_id);
      const TrueView v = VisibleTruth(s, true_strands, vis[sd]["strands"], stride);
      for (int source = 0; source < 2; ++source)
        for (DslrMapping mapping : {DslrMapping::kProjective, DslrMapping::kThesis640})
          for (int k = 1; k <= 4; ++k) {
            if (mapping == DslrMapping::kThesis640 && k > 1) continue;
            LiftOptions o;
            o.sample_step_px = 0;
            o.min_points = 1;
            o.map.mapping = mapping;
            o.surface = OrDie(ParseSurfaceEstimate(surface), "--surface");
            o.surface_window_px = window_px;
            o.surface_window_factor = window_factor;
            o.layer_band_m = layer_band_m;
            o.fallback_without_reference = without_reference;
            const std::vector<Eigen::Vector3f> cloud = ThinCloud(source == 0 ? clouds[si] : hair_clouds[si], k);
            const CheckFigures f = Check(o, s, cloud, v);
            std::printf("%-9s %-10s %-8s %7zu/%-7zu %7zu/%-7zu %6.1f%% %5.2f mm %7.2f %7.1f%% %7.2f/%-7.2f %7.2f/%-7.2f %6.2f %6.2f\n", sd.c_str(),
                        DslrMappingName(mapping), ((source == 0 ? "all " : "hair ") + std::string(k == 1 ? "1" : ("1/" + std::to_string(k)))).c_str(),
                        f.summary.strands_2d, f.summary.points_2d, f.summary.strands_3d, f.summary.points_3d, 100 * f.lifted_share, f.median_mm,
                        f.p90_mm, 100 * f.fallback_share, f.direct_median_mm, f.direct_p90_mm, f.fallback_median_mm, f.fallback_p90_mm, f.map_s,
                        f.lift_s);
          }
    }
  }
  return 0;
}
