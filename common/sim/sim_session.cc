#include "common/sim/sim_session.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/sim/raster.h"
#include "common/sim/scene.h"

namespace hair::sim {

using nlohmann::json;

namespace {

StationDevices DevicesOf(const StationCalibration& f) {
  StationDevices d;
  d.station_id = f.station_id;
  d.hostname = "sim-station-" + std::to_string(f.station_id);
  std::string serial = "SIM" + std::to_string(f.station_id);
  d.devices = {{"depth", "sim", serial + "-D", "simulated Kinect v1 depth", f.depth},
               {"ir", "sim", serial + "-D", "simulated Kinect v1 IR", f.ir},
               {"kinect_rgb", "sim", serial + "-C", "simulated Kinect v1 RGB (not registered)", f.rgb},
               {"dslr", "sim", serial + "-S", "simulated Canon 500D class, 20 mm", f.dslr}};
  return d;
}

json MatrixJson(const RigidTransform& t) {
  Eigen::Matrix4d m = t.Matrix();
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

// truth/<session>/strands_meta.json: the groom structure of strands.hair, strand i of one array
// being strand i of the file (every rendered strand):
//   {"strands": N, "guides": G,
//    "clump": [N ints]   the clump of each strand (the index of its guide's strand),
//    "guide": [N ints]}  the guide strand a child was interpolated from, -1 for a guide.
// A model without that structure is written as all guides, each its own clump.
json StrandsMetaJson(const HairModel& hair) {
  const size_t n = hair.strands.size();
  json clump = json::array(), guide = json::array();
  size_t guides = 0;
  for (size_t i = 0; i < n; ++i) {
    const int g = i < hair.guide.size() ? hair.guide[i] : -1;
    guides += g < 0;
    clump.push_back(i < hair.clump.size() ? hair.clump[i] : int(i));
    guide.push_back(g);
  }
  return {{"strands", n}, {"guides", guides}, {"clump", std::move(clump)}, {"guide", std::move(guide)}};
}

Status WriteBytes(const fs::path& p, const Result<Bytes>& bytes) {
  if (!bytes.ok()) return bytes.status();
  return WriteFileAtomic(p, *bytes);
}

}  // namespace

Status WriteRigTruth(const SimRig& rig, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out / "truth", ec);
  if (ec) return IoError("cannot create " + (out / "truth").string() + ": " + ec.message());
  RigCalibration t = rig.truth;
  t.created_utc = UtcIso8601(WallClockNs());
  return WriteRigCalibration(out / "truth" / "rig.yaml", t);
}

Status SimCaptureOptions::Validate() const {
  if (out.empty()) return InvalidArgument("simulated capture: no output folder (out) given");
  if (threads < 0 || threads > 256) return InvalidArgument("simulated capture: threads must be 0..256, got " + std::to_string(threads));
  return render.Validate();
}

Result<SimCaptureResult> WriteSimCapture(const SimRig& rig, const Scene& scene, const SimCaptureOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  int64_t wall = o.wall_ns ? o.wall_ns : WallClockNs();
  HAIR_ASSIGN_OR_RETURN(std::string name, SessionFolderName(wall, o.label));
  HAIR_ASSIGN_OR_RETURN(SessionWriter writer, SessionWriter::Begin(o.out / "sessions", name));
  HAIR_RETURN_IF_ERROR(WriteRigTruth(rig, o.out));

  const size_t n = rig.truth.stations.size();
  std::vector<std::optional<Result<StationCapture>>> caps(n);
  std::atomic<size_t> next{0};
  int threads = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 0; t < std::min<int>(threads, int(n)); ++t) {
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < n;) {
        StationRenderOptions ro = o.render;
        ro.ir = ro.ir || o.calibration;
        caps[i] = RenderStation(scene, rig.truth.stations[i], ro);
      }
    });
  }
  for (auto& th : pool) th.join();

  SimCaptureResult result;
  SessionManifest m;
  m.capture_id = "sim-" + name;
  m.kind = o.calibration ? "CAPTURE_KIND_CALIBRATION" : "CAPTURE_KIND_HAIR";
  m.label = o.label;
  m.created_utc = UtcIso8601(wall);
  m.software_version = std::string("hair-sim ") + HAIR_VERSION;
  m.depth_unit_m = o.render.depth_unit_m;
  m.source = "simulator";
  fs::path truth_dir = o.out / "truth" / name;
  std::error_code ec;
  fs::create_directories(truth_dir, ec);
  if (ec) return IoError("cannot create " + truth_dir.string() + ": " + ec.message());
  json visibility = json::object();
  for (size_t i = 0; i < n; ++i) {
    if (!caps[i]->ok()) return caps[i]->status().WithContext("station " + std::to_string(rig.truth.stations[i].station_id));
    const StationCapture& c = caps[i]->value();
    const std::string sd = StationFolder(c.station_id);
    HAIR_ASSIGN_OR_RETURN(Bytes depth_png, EncodeDepthPng(c.depth));
    HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/depth.png", depth_png));
    HAIR_ASSIGN_OR_RETURN(Bytes count_png, EncodeGrayPng(c.depth.width, c.depth.height, c.depth_count));
    HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/depth_count.png", count_png));
    HAIR_ASSIGN_OR_RETURN(Bytes rgb_png, EncodeColorPng(c.kinect_rgb));
    HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/kinect_rgb.png", rgb_png));
    if (!c.dslr_jpeg.empty()) HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/dslr.jpg", c.dslr_jpeg));
    if (!c.ir.empty()) {
      HAIR_ASSIGN_OR_RETURN(Bytes ir_png, EncodeGrayPng(c.depth.width, c.depth.height, c.ir));
      HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/ir.png", ir_png));
    }
    HAIR_RETURN_IF_ERROR(writer.AddFile(sd + "/device.json", StationDevicesToJson(DevicesOf(rig.factory[i]))));
    ManifestStation ms;
    ms.station_id = c.station_id;
    ms.present = true;
    ms.depth_frames = o.render.depth_frames;
    ms.frame_skews_ms.assign(size_t(o.render.depth_frames), 0.0);
    m.stations.push_back(ms);
    result.station_seconds.push_back(c.render_time_s);

    fs::path td = truth_dir / sd;
    fs::create_directories(td, ec);
    HAIR_RETURN_IF_ERROR(WriteBytes(td / "hair_mask_depth.png", EncodeGrayPng(c.depth.width, c.depth.height, c.truth.hair_mask_depth)));
    if (!c.truth.hair_mask_dslr.empty()) {
      const Intrinsics& k = rig.truth.stations[i].dslr;
      HAIR_RETURN_IF_ERROR(WriteBytes(td / "hair_mask_dslr.png", EncodeGrayPng(k.width, k.height, c.truth.hair_mask_dslr)));
    }
    if (scene.hair) {
      json strands = json::array();
      size_t visible = 0, total = 0;
      for (const auto& vis : c.truth.strand_point_visible) {
        std::string bits(vis.size(), '0');
        for (size_t k = 0; k < vis.size(); ++k)
          if (vis[k]) {
            bits[k] = '1';
            ++visible;
          }
        total += vis.size();
        strands.push_back(bits);
      }
      visibility[sd] = {{"visible_points", visible}, {"total_points", total}, {"strands", strands}};
    }
  }
  HAIR_ASSIGN_OR_RETURN(result.session_dir, writer.Commit(m));

  // Truth, apart from the session; nothing in the pipeline reads it.
  json scene_json = json::parse(o.scene_json, nullptr, false);
  if (scene_json.is_discarded()) scene_json = json::object();
  scene_json["session"] = name;
  scene_json["kind"] = o.calibration ? "calibration" : "hair";
  scene_json["rig"] = "../rig.yaml";
  if (scene.board) {
    const Board& b = *scene.board;
    json corners = json::array();
    for (const auto& c : b.CornersInRig()) corners.push_back({c.x(), c.y(), c.z()});
    scene_json["board"] = {{"cols", b.options.cols},
                           {"rows", b.options.rows},
                           {"square_m", b.options.square_m},
                           {"margin_m", b.options.margin_m},
                           {"rig_from_board", MatrixJson(b.rig_from_board)},
                           {"corners_in_rig", corners}};
  }
  if (scene.hair) {
    scene_json["strands"] = scene.hair->strands.size();
    scene_json["points"] = scene.hair->NumPoints();
    HAIR_RETURN_IF_ERROR(WriteHairFile(truth_dir / "strands.hair", HairFile::FromStrands(scene.hair->strands, "hair-sim truth, metres, rig frame")));
    HAIR_RETURN_IF_ERROR(WriteFileAtomic(truth_dir / "strands_meta.json", StrandsMetaJson(*scene.hair).dump() + "\n"));
    scene_json["strands_meta"] = "strands_meta.json";
    HAIR_RETURN_IF_ERROR(WriteFileAtomic(truth_dir / "visibility.json", visibility.dump()));
  }
  if (scene.head) {
    // The cranium's ellipsoid (Head::centre_m, semi_axes_m): the truth a skull fit is scored against.
    const Head& h = *scene.head;
    scene_json["head_centre_m"] = {h.centre_m.x(), h.centre_m.y(), h.centre_m.z()};
    scene_json["head_semi_axes_m"] = {h.semi_axes_m.x(), h.semi_axes_m.y(), h.semi_axes_m.z()};
    HAIR_RETURN_IF_ERROR(WritePlyMesh(truth_dir / "head.ply", scene.head->mesh));
  }
  // The rest of the subject (the body, the wig's stand): hair-eval measures fused clouds against it too.
  if (const TriangleMesh body = SubjectBodySurface(scene); !body.triangles.empty()) HAIR_RETURN_IF_ERROR(WritePlyMesh(truth_dir / "body.ply", body));
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(truth_dir / "scene.json", scene_json.dump(2) + "\n"));
  result.truth_dir = truth_dir;
  for (const auto& e : fs::recursive_directory_iterator(result.session_dir))
    if (e.is_regular_file()) result.bytes += e.file_size();
  result.seconds = watch.ElapsedS();
  return result;
}

Status CalibrationPlanOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(board.Validate());
  if (poses_per_pair < 0 || poses_per_pair > 500) return InvalidArgument("calibration: poses_per_pair must be 0..500");
  if (poses_per_station < 0 || poses_per_station > 500) return InvalidArgument("calibration: poses_per_station must be 0..500");
  return Status::Ok();
}

namespace {

bool SeesWholeBoard(const StationCalibration& s, const Board& b) {
  const double margin_px = 10;
  struct View {
    Intrinsics k;
    RigidTransform cam_from_rig;
  };
  for (const View& v : {View{s.ir, DepthFromRig(s)}, View{s.rgb, RgbFromRig(s)}, View{s.dslr, DslrFromRig(s)}}) {
    RenderCamera cam(v.k, v.cam_from_rig);
    // The printed side must face the camera, at no more than 60 degrees.
    Eigen::Vector3d n = (v.cam_from_rig * b.rig_from_board).rotation * Eigen::Vector3d::UnitZ();
    Eigen::Vector3d c = v.cam_from_rig * b.CentreInRig();
    if (n.dot(c.normalized()) < std::cos(DegToRad(60))) return false;
    Eigen::Vector4d e = b.Extent();
    for (double x : {e[0], e[1]})
      for (double y : {e[2], e[3]}) {
        Eigen::Vector2d px;
        if (!cam.ToPixel(v.cam_from_rig * (b.rig_from_board * Eigen::Vector3d(x, y, 0)), &px)) return false;
        if (px.x() < margin_px || px.y() < margin_px || px.x() > v.k.width - margin_px || px.y() > v.k.height - margin_px) return false;
      }
  }
  return true;
}

// A board facing along -facing (its printed side towards +facing), upright, with small random tilts.
RigidTransform BoardPose(const Board& b, const Eigen::Vector3d& centre, const Eigen::Vector3d& facing, double tilt_deg, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Vector3d z = -facing.normalized();
  Eigen::Vector3d y = (Eigen::Vector3d(0, -1, 0) - z * z.dot(Eigen::Vector3d(0, -1, 0))).normalized();
  Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  double k = DegToRad(tilt_deg);
  Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(k * u(rng), x) * Eigen::AngleAxisd(k * u(rng), y) * Eigen::AngleAxisd(0.5 * k * u(rng), z)).toRotationMatrix();
  r = tilt * r;
  Eigen::Vector4d e = b.Extent();
  Eigen::Vector3d local_centre(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0);
  return RigidTransform(r, centre - r * local_centre);
}

}  // namespace

Result<std::vector<BoardPlacement>> PlanCalibrationBoards(const SimRig& rig, const CalibrationPlanOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<BoardPlacement> out;
  const auto& st = rig.truth.stations;
  const int n = int(st.size());
  auto label = [](const std::string& base, int k) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%02d", k);
    return base + "-" + buf;
  };
  for (int a = 0; a < n && n > 1; ++a) {
    int b = (a + 1) % n;
    if (n == 2 && a == 1) break;
    Eigen::Vector3d ca = st[a].rig_from_station.translation, cb = st[b].rig_from_station.translation;
    Eigen::Vector3d mid = Eigen::Vector3d(ca.x() + cb.x(), 0, ca.z() + cb.z()).normalized();
    for (int k = 0; k < o.poses_per_pair; ++k) {
      bool placed = false;
      for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
        Board board{o.board, {}};
        Eigen::Vector3d centre = (0.2 + 0.35 * u(rng)) * mid + Eigen::Vector3d(0, 0.25 * (u(rng) - 0.5), 0);
        centre += 0.15 * (u(rng) - 0.5) * Eigen::Vector3d(-mid.z(), 0, mid.x());
        board.rig_from_board = BoardPose(board, centre, mid, 20, rng);
        if (SeesWholeBoard(st[a], board) && SeesWholeBoard(st[b], board)) {
          out.push_back({board,
                         label("calib-pair-" + std::to_string(st[a].station_id) + "-" + std::to_string(st[b].station_id), k),
                         {st[a].station_id, st[b].station_id}});
          placed = true;
        }
      }
      if (!placed)
        return FailedPrecondition("calibration plan: no board pose is fully visible to stations " + std::to_string(st[a].station_id) + " and " +
                                  std::to_string(st[b].station_id) + "; the board may be too large for this rig");
    }
  }
  for (int a = 0; a < n; ++a) {
    Eigen::Vector3d c = st[a].rig_from_station.translation;
    Eigen::Vector3d axis = st[a].rig_from_station.R().col(2);
    for (int k = 0; k < o.poses_per_station; ++k) {
      bool placed = false;
      for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
        Board board{o.board, {}};
        Eigen::Vector3d centre =
            c + (0.75 + 0.4 * u(rng)) * axis + st[a].rig_from_station.R() * Eigen::Vector3d(0.3 * (u(rng) - 0.5), 0.2 * (u(rng) - 0.5), 0);
        board.rig_from_board = BoardPose(board, centre, -axis, 40, rng);
        if (SeesWholeBoard(st[a], board)) {
          out.push_back({board, label("calib-intrinsics-" + std::to_string(st[a].station_id), k), {st[a].station_id}});
          placed = true;
        }
      }
      if (!placed) return FailedPrecondition("calibration plan: no board pose fills station " + std::to_string(st[a].station_id) + "'s views");
    }
  }
  return out;
}

}  // namespace hair::sim
