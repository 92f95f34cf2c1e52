#include "server/pipeline/strand_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/core/parallel.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "common/io/strands_json.h"
#include "server/calib/dslr_map.h"
#include "server/export/overlay.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Result<SegmentationMethod> ParseSegmentationMethod(const std::string& name) {
  if (name == "default") return SegmentationMethod::kDefault;
  if (name == "thesis") return SegmentationMethod::kThesis;
  return InvalidArgument("segmentation method '" + name + "': expected 'default' or 'thesis'");
}

const char* SegmentationMethodName(SegmentationMethod m) { return m == SegmentationMethod::kThesis ? "thesis" : "default"; }

Status StrandSessionOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(segment.Validate().WithContext("segmentation"));
  HAIR_RETURN_IF_ERROR(thesis_segment.Validate().WithContext("thesis segmentation"));
  HAIR_RETURN_IF_ERROR(head_region.Validate().WithContext("head region"));
  HAIR_RETURN_IF_ERROR(hair_points.Validate().WithContext("hair points"));
  HAIR_RETURN_IF_ERROR(skull.Validate().WithContext("skull"));
  HAIR_RETURN_IF_ERROR(orientation.Validate().WithContext("orientation"));
  HAIR_RETURN_IF_ERROR(trace.Validate().WithContext("trace"));
  HAIR_RETURN_IF_ERROR(lift.Validate().WithContext("lifting"));
  HAIR_RETURN_IF_ERROR(connection.Validate().WithContext("connection"));
  HAIR_RETURN_IF_ERROR(smoothing.Validate().WithContext("smoothing"));
  HAIR_RETURN_IF_ERROR(merge.Validate().WithContext("merge"));
  HAIR_RETURN_IF_ERROR(roots.Validate().WithContext("roots"));
  if (!(bare_surface_reach_m > 0)) return InvalidArgument("bare_surface_reach_m must be > 0, got " + std::to_string(bare_surface_reach_m));
  if (head_region_dilate_px < 0) return InvalidArgument("head_region_dilate_px must be >= 0, got " + std::to_string(head_region_dilate_px));
  for (int k : table6_keep_one_in)
    if (k < 1) return InvalidArgument("table6_keep_one_in: every entry must be >= 1, got " + std::to_string(k));
  if (overlay_width_px < 64) return InvalidArgument("overlay_width_px must be >= 64, got " + std::to_string(overlay_width_px));
  if (threads < 1 || threads > 16) return InvalidArgument("threads must be 1..16, got " + std::to_string(threads));
  return Status::Ok();
}

std::string StrandSessionSummary::BriefReport() const {
  std::string s = StageSummary::BriefReport() + ": " + std::to_string(views.size()) + " views, " + std::to_string(final_strands) + " strands of " +
                  std::to_string(final_points) + " points";
  if (!skipped.empty()) s += ", " + std::to_string(skipped.size()) + " stations skipped";
  return s;
}

namespace {

size_t CountPoints(const std::vector<Strand>& strands) {
  size_t n = 0;
  for (const Strand& s : strands) n += s.points.size();
  return n;
}

// Everything one view carries from the first pass (segmentation, hair points) to the second.
struct View {
  int station_id = 0;
  const StationCalibration* station = nullptr;
  ColorImage photo;
  std::vector<Eigen::Vector3f> cloud;  // fused/station-<n>.ply, rig frame
  strands::SegmentationResult segmentation;
  strands::HairPointsResult hair;
  std::vector<strands::Strand2d> strands_2d;
  strands::LiftResult lifted;
  strands::ConnectionResult connected;
  strands::SmoothingResult smoothed;
  StrandViewReport report;
};

strands::PixelBox MaskBounds(const strands::Mask& m) {
  int x0 = m.width, y0 = m.height, x1 = -1, y1 = -1;
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x)
      if (m.at(x, y)) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
      }
  if (x1 < 0) return {};
  return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

Status WriteMask(const fs::path& path, const strands::Mask& m) {
  HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeGrayPng(m.width, m.height, m.data));
  return WriteFileAtomic(path, png);
}

Status WriteColor(const fs::path& path, const Result<ColorImage>& image) {
  if (!image.ok()) return image.status();
  HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeColorPng(*image));
  return WriteFileAtomic(path, png);
}

// Stage 1 and 2 of one view: the DSLR photo, its hair mask and its hair points.
Status SegmentView(const StrandSessionOptions& o, const fs::path& session, const SessionManifest& manifest,
                   const std::vector<Eigen::Vector3f>& head_points, const StrandAnnotations* annotations, View* v) {
  Stopwatch sw;
  HAIR_ASSIGN_OR_RETURN(StationFrames frames, LoadStationFrames(session, manifest, v->station_id));
  if (frames.dslr_jpeg.empty())
    return FailedPrecondition("station " + std::to_string(v->station_id) + ": the session has no dslr.jpg; the strand stage needs the DSLR photo");
  HAIR_ASSIGN_OR_RETURN(v->photo, DecodeColor(frames.dslr_jpeg));
  if (v->photo.width != v->station->dslr.width || v->photo.height != v->station->dslr.height)
    return FailedPrecondition("station " + std::to_string(v->station_id) + ": dslr.jpg is " + std::to_string(v->photo.width) + "x" +
                              std::to_string(v->photo.height) + " but the calibration's DSLR is " + std::to_string(v->station->dslr.width) + "x" +
                              std::to_string(v->station->dslr.height));
  strands::SegmentationPriors priors;
  priors.head_region = strands::ProjectRegion(*v->station, head_points, o.head_region_dilate_px);
  const AnnotationView* av = annotations ? annotations->View(v->station_id) : nullptr;
  if (av && av->crop_box) priors.head_box = {(*av->crop_box)[0], (*av->crop_box)[1], (*av->crop_box)[2], (*av->crop_box)[3]};
  if (o.segmentation == SegmentationMethod::kThesis) {
    strands::PixelBox crop = priors.head_box.empty() ? MaskBounds(priors.head_region) : priors.head_box;
    if (crop.empty()) crop = {0, 0, v->photo.width, v->photo.height};
    HAIR_ASSIGN_OR_RETURN(v->segmentation, strands::SegmentHairThesis(o.thesis_segment, v->photo, crop));
  } else {
    HAIR_ASSIGN_OR_RETURN(v->segmentation, strands::SegmentHair(o.segment, v->photo, priors));
  }
  v->report.segment_s = sw.ElapsedS();
  HAIR_ASSIGN_OR_RETURN(v->hair, strands::ExtractHairPoints(o.hair_points, *v->station, v->cloud, v->segmentation.mask));
  v->report.cloud_points = v->cloud.size();
  v->report.hair_pixels = v->hair.summary.hair_pixels;
  v->report.hair_points = v->hair.summary.hair_points;
  return Status::Ok();
}

// Stages 4-7 of one view: 2D strands, lifting (and Table 6), connection, smoothing.
Status StrandView(const StrandSessionOptions& o, const strands::SkullResult& skull, const StrandAnnotations* annotations, View* v) {
  StrandViewReport& r = v->report;
  const AnnotationView* av = annotations ? annotations->View(v->station_id) : nullptr;
  if (annotations) {
    r.source_2d = "manual";
    if (!av) r.notes.push_back("the annotation file has no strands for this station");
    if (av)
      for (const AnnotatedStrand& a : av->strands) {
        strands::Strand2d s;
        for (const auto& p : a.points_px) s.points.emplace_back(p[0], p[1]);
        v->strands_2d.push_back(std::move(s));
      }
  } else if (r.hair_pixels == 0) {
    // A view whose mask holds no hair (a station that sees only the face, or a segmentation that
    // found nothing) gives no 2D strands; the other views go on.
    r.source_2d = "auto";
    r.notes.push_back("the hair mask is empty: no automatic 2D strands from this view");
  } else {
    r.source_2d = "auto";
    Stopwatch sw;
    HAIR_ASSIGN_OR_RETURN(strands::OrientationResult field, strands::ComputeOrientationField(o.orientation, v->photo, v->segmentation.mask));
    r.orientation_s = sw.ElapsedS();
    sw.Restart();
    strands::TraceHints hints;
    const Eigen::Vector3d centre_station = v->station->rig_from_station.Inverse() * ScalpSphere(skull).centre_m;
    if (auto px = calib::ProjectToDslr(*v->station, centre_station)) hints.scalp_centre_px = *px;
    HAIR_ASSIGN_OR_RETURN(strands::TraceResult traced, strands::TraceStrands(o.trace, field.field, v->segmentation.mask, hints));
    r.trace_s = sw.ElapsedS();
    if (!traced.summary.converged()) r.notes.push_back("tracing: " + traced.summary.BriefReport());
    v->strands_2d = std::move(traced.strands);
  }
  r.strands_2d = v->strands_2d.size();
  for (const auto& s : v->strands_2d) r.points_2d += s.points.size();

  Stopwatch sw;
  HAIR_ASSIGN_OR_RETURN(strands::DslrPointMap map, strands::DslrPointMap::Build(o.lift.map, *v->station, v->cloud));
  HAIR_ASSIGN_OR_RETURN(v->lifted, strands::LiftStrands(o.lift, map, v->station_id, v->strands_2d));
  r.lift_s = sw.ElapsedS();
  r.strands_3d = v->lifted.strands.size();
  r.points_3d = CountPoints(v->lifted.strands);
  r.fallback_points = v->lifted.summary.lifted_fallback;
  for (int k : o.table6_keep_one_in) {
    const std::vector<Eigen::Vector3f> thin = k == 1 ? v->cloud : strands::ThinCloud(v->cloud, k);
    HAIR_ASSIGN_OR_RETURN(strands::LiftResult l, strands::LiftStrands(o.lift, *v->station, thin, v->strands_2d));
    r.table6.push_back({size_t(k), thin.size(), l.strands.size(), CountPoints(l.strands)});
  }

  sw.Restart();
  const std::optional<strands::Sphere> sphere = ScalpSphere(skull);
  HAIR_ASSIGN_OR_RETURN(v->connected, strands::ConnectPieces(o.connection, v->lifted.strands, sphere));
  r.connect_s = sw.ElapsedS();
  r.strands_before_connection = v->connected.summary.strands_before;
  r.strands_after_connection = v->connected.summary.strands_after;
  r.connections = v->connected.summary.connections;
  sw.Restart();
  HAIR_ASSIGN_OR_RETURN(v->smoothed, strands::SmoothStrands(o.smoothing, v->connected.strands));
  r.smooth_s = sw.ElapsedS();
  return Status::Ok();
}

}  // namespace

RigidTransform SubjectFromRig(const RigCalibration& rig) {
  if (rig.stations.empty()) return {};
  // Up: the stations' cameras stand upright, so the mean of their up directions (-y in OpenCV
  // axes) is the vertical; their tilts toward the subject cancel around the ring.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const StationCalibration& st : rig.stations) {
    const Eigen::Matrix3d r = st.rig_from_station.R();
    up += -r.col(1);
    const Eigen::Vector3d d = r.col(2).normalized(), c = st.rig_from_station.translation;
    const Eigen::Matrix3d q = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += q;
    b += q * c;
  }
  up.normalize();
  // Origin: the point nearest every station's optical axis (least squares), the capture centre.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (rig.stations.size() >= 2 && std::abs(a.determinant()) > 1e-9) centre = a.ldlt().solve(b);
  // +Z: toward the first station, in the horizontal plane.
  Eigen::Vector3d z = rig.stations.front().rig_from_station.translation - centre;
  z -= z.dot(up) * up;
  if (z.norm() < 1e-9) z = Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ().dot(up) * up;
  z.normalize();
  Eigen::Matrix3d rig_from_subject_r;
  rig_from_subject_r.col(0) = up.cross(z);
  rig_from_subject_r.col(1) = up;
  rig_from_subject_r.col(2) = z;
  return RigidTransform(rig_from_subject_r, centre).Inverse();
}

strands::Sphere ScalpSphere(const strands::SkullResult& skull) {
  if (!skull.ellipsoid) return skull.robust;
  return {skull.ellipsoid->centre_m, skull.ellipsoid->semi_axes_m.mean()};
}

strands::Ellipsoid ScalpEllipsoid(const strands::SkullResult& skull) {
  if (skull.ellipsoid) return *skull.ellipsoid;
  return {skull.robust.centre_m, Eigen::Vector3d::Constant(skull.robust.radius_m)};
}

namespace {

// Stage 3, the skull: every view's hair points, and the bare head surface: the fused points some
// DSLR sees that lie outside every view's hair mask, within reach of the hair-only fit's centre.
Result<strands::SkullResult> EstimateSessionSkull(const StrandSessionOptions& o, const std::vector<View>& views,
                                                  const std::vector<Eigen::Vector3f>& fused) {
  std::vector<Eigen::Vector3f> hair_points, surface;
  for (const View& v : views) hair_points.insert(hair_points.end(), v.hair.points_rig.begin(), v.hair.points_rig.end());
  std::vector<uint8_t> in_hair(fused.size(), 0), seen(fused.size(), 0);
  for (const View& v : views) {
    HAIR_ASSIGN_OR_RETURN(strands::DslrPointMap map, strands::DslrPointMap::Build(o.hair_points.map, *v.station, fused));
    const strands::Mask& mask = v.segmentation.mask;
    for (size_t i = 0; i < fused.size(); ++i) {
      if (!map.visible(i)) continue;
      seen[i] = 1;
      const Eigen::Vector2f& px = map.pixel(i);
      const int x = std::clamp(int(std::lround(px.x())), 0, mask.width - 1), y = std::clamp(int(std::lround(px.y())), 0, mask.height - 1);
      if (mask.at(x, y)) in_hair[i] = 1;
    }
  }
  HAIR_ASSIGN_OR_RETURN(const strands::SkullResult hair_only, strands::EstimateSkull(o.skull, hair_points, {}));
  for (size_t i = 0; i < fused.size(); ++i)
    if (seen[i] && !in_hair[i] && (fused[i].cast<double>() - hair_only.thesis.centre_m).norm() < o.bare_surface_reach_m) surface.push_back(fused[i]);
  return strands::EstimateSkull(o.skull, hair_points, surface);
}

// A view's 2D strands as an annotation-file view (strands2d.json).
AnnotationView AnnotationViewOf(const View& v) {
  AnnotationView av;
  av.station = v.station_id;
  av.image = StationFolder(v.station_id) + "/dslr.jpg";
  av.width = v.photo.width;
  av.height = v.photo.height;
  const strands::PixelBox& box = v.segmentation.summary.box;
  if (!box.empty()) av.crop_box = std::array<int, 4>{box.x, box.y, box.width, box.height};
  for (size_t i = 0; i < v.strands_2d.size(); ++i) {
    AnnotatedStrand a;
    a.id = int(i);
    for (const auto& p : v.strands_2d[i].points)
      a.points_px.push_back({std::clamp(p.x(), 0.0, double(v.photo.width - 1)), std::clamp(p.y(), 0.0, double(v.photo.height - 1))});
    if (a.points_px.size() >= 2) av.strands.push_back(std::move(a));
  }
  return av;
}

json SphereJson(const strands::Sphere& s) { return {{"centre_m", {s.centre_m.x(), s.centre_m.y(), s.centre_m.z()}}, {"radius_m", s.radius_m}}; }

json SkullJson(const strands::SkullResult& k, const RigidTransform& subject_from_rig) {
  json j = {{"thesis", SphereJson(k.thesis)},
            {"robust", SphereJson(k.robust)},
            {"scalp", SphereJson(ScalpSphere(k))},
            {"summary", k.summary.BriefReport()}};
  const Eigen::Matrix4d m = subject_from_rig.Matrix();
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  j["subject_from_rig"] = rows;  // the frame the stages worked in: +Y up, origin at the capture centre
  j["hair_points"] = k.summary.hair_points;
  j["surface_points"] = k.summary.surface_points;
  j["sphere_inliers"] = k.summary.sphere_inliers;
  j["sphere_rms_m"] = k.summary.sphere_rms_m;
  if (k.ellipsoid)
    j["ellipsoid"] = {{"centre_m", {k.ellipsoid->centre_m.x(), k.ellipsoid->centre_m.y(), k.ellipsoid->centre_m.z()}},
                      {"semi_axes_m", {k.ellipsoid->semi_axes_m.x(), k.ellipsoid->semi_axes_m.y(), k.ellipsoid->semi_axes_m.z()}}};
  return j;
}

std::vector<StrandRecord> Records(const std::vector<Strand>& strands, int view, const std::string& provenance) {
  std::vector<StrandRecord> out;
  out.reserve(strands.size());
  for (size_t i = 0; i < strands.size(); ++i) out.push_back({int(i), view, provenance, strands[i]});
  return out;
}

}  // namespace

Result<StrandSessionResult> RunStrandSession(const StrandSessionOptions& o, const fs::path& session, const fs::path& calibration,
                                             const fs::path& fused_dir, const fs::path& out_dir) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  Stopwatch total;
  HAIR_ASSIGN_OR_RETURN(SessionManifest manifest, ReadManifest(session));
  if (manifest.IsCalibration()) return InvalidArgument(session.string() + ": a calibration session; the strand stage needs a hair session");
  HAIR_ASSIGN_OR_RETURN(RigCalibration rig, ReadRigCalibration(calibration));
  // Every stage works in the subject frame (+Y up, origin at the capture centre), whatever frame
  // the calibration chose; the outputs go back into the calibration's rig frame.
  const RigidTransform subject_from_rig = SubjectFromRig(rig), rig_from_subject = subject_from_rig.Inverse();
  for (StationCalibration& st : rig.stations) st.rig_from_station = subject_from_rig * st.rig_from_station;
  auto to_subject = [&](std::vector<Eigen::Vector3f>* pts) {
    for (auto& p : *pts) p = (subject_from_rig * p.cast<double>()).cast<float>();
  };
  auto to_rig = [&](std::vector<Strand> strands) {
    for (Strand& st : strands)
      for (auto& p : st.points) {
        const Eigen::Vector3d q = rig_from_subject * Eigen::Vector3d(p[0], p[1], p[2]);
        p = {float(q.x()), float(q.y()), float(q.z())};
      }
    return strands;
  };
  HAIR_ASSIGN_OR_RETURN(PlyData fused, ReadPly(fused_dir / "fused.ply"));
  to_subject(&fused.cloud.points);
  if (fused.cloud.points.empty()) return FailedPrecondition((fused_dir / "fused.ply").string() + ": no points; run hair-fuse first");
  std::optional<StrandAnnotations> annotations;
  if (!o.annotations.empty()) {
    HAIR_ASSIGN_OR_RETURN(annotations, ReadStrandAnnotations(o.annotations));
  }
  const StrandAnnotations* ann = annotations ? &*annotations : nullptr;

  StrandSessionResult result;
  StrandSessionSummary& sum = result.summary;
  std::vector<View> views;
  for (const auto& s : manifest.stations) {
    if (!s.present) {
      sum.skipped.push_back("station " + std::to_string(s.station_id) + ": " + (s.missing_reason.empty() ? "missing" : s.missing_reason));
      continue;
    }
    const StationCalibration* st = rig.Station(s.station_id);
    if (!st) {
      sum.skipped.push_back("station " + std::to_string(s.station_id) + ": not in the calibration " + calibration.string());
      continue;
    }
    View v;
    v.station_id = s.station_id;
    v.station = st;
    v.report.station_id = s.station_id;
    const fs::path ply = fused_dir / ("station-" + std::to_string(s.station_id) + ".ply");
    Result<PlyData> cloud = ReadPly(ply);
    if (!cloud.ok()) return cloud.status().WithContext("station " + std::to_string(s.station_id) + "'s fused cloud (hair-fuse writes it)");
    v.cloud = std::move(cloud->cloud.points);
    to_subject(&v.cloud);
    views.push_back(std::move(v));
  }
  if (views.empty()) return FailedPrecondition(session.string() + ": no station has both a capture and a calibration");
  HAIR_ASSIGN_OR_RETURN(const std::vector<Eigen::Vector3f> head_points, strands::HeadRegionPoints(o.head_region, fused.cloud.points));

  // Progress: the first pass (segmentation) is 0.05..0.4, the skull 0.45, the second pass
  // (strands) 0.5..0.9, merging and writing the rest. Calls are serialised for the caller.
  std::mutex progress_mutex;
  bool cancelled = false;
  size_t views_done = 0;
  auto report = [&](double fraction, const std::string& step) {
    std::lock_guard<std::mutex> lock(progress_mutex);
    if (!cancelled && !ReportProgress(o.progress, fraction, step)) cancelled = true;
    return !cancelled;
  };
  auto stopped = [&] {
    std::lock_guard<std::mutex> lock(progress_mutex);
    return cancelled;
  };
  auto view_done = [&](double from, double to, const std::string& what) {
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++views_done;
    const std::string step = what + " view " + std::to_string(views_done) + " of " + std::to_string(views.size());
    if (!cancelled && !ReportProgress(o.progress, from + (to - from) * double(views_done) / double(views.size()), step)) cancelled = true;
  };
  const Status cancelled_status = Cancelled("the strand stage was cancelled");
  if (!report(0.05, "segmenting " + std::to_string(views.size()) + " views")) return cancelled_status;
  std::vector<Status> status(views.size(), Status::Ok());
  ParallelFor(views.size(), std::min<int>(o.threads, int(views.size())), [&](size_t i) {
    if (stopped()) return;
    status[i] = SegmentView(o, session, manifest, head_points, ann, &views[i]).WithContext("station " + std::to_string(views[i].station_id));
    view_done(0.05, 0.4, "segmented");
  });
  if (cancelled) return cancelled_status;
  for (const Status& s : status) HAIR_RETURN_IF_ERROR(s);

  if (!report(0.45, "fitting the skull")) return cancelled_status;
  HAIR_ASSIGN_OR_RETURN(result.skull, EstimateSessionSkull(o, views, fused.cloud.points));
  sum.skull = result.skull.summary;

  views_done = 0;
  if (!report(0.5, "tracing and lifting strands")) return cancelled_status;
  ParallelFor(views.size(), std::min<int>(o.threads, int(views.size())), [&](size_t i) {
    if (stopped()) return;
    status[i] = StrandView(o, result.skull, ann, &views[i]).WithContext("station " + std::to_string(views[i].station_id));
    view_done(0.5, 0.9, "strands of");
  });
  if (cancelled) return cancelled_status;
  for (const Status& s : status) HAIR_RETURN_IF_ERROR(s);
  if (!report(0.92, "merging the views")) return cancelled_status;

  // Stage 8: every view's strands into one set, duplicates merged, roots onto the scalp, then
  // resampled to the control points the export takes.
  std::vector<std::vector<Strand>> per_view;
  for (const View& v : views) per_view.push_back(v.smoothed.strands);
  HAIR_ASSIGN_OR_RETURN(strands::MergeResult merged, strands::MergeViews(o.merge, per_view));
  sum.merge = merged.summary;
  strands::RootOptions roots = o.roots;
  roots.threads = o.threads;
  HAIR_ASSIGN_OR_RETURN(strands::RootResult rooted, strands::AttachRoots(roots, merged.strands, ScalpEllipsoid(result.skull)));
  sum.roots = rooted.summary;
  for (size_t i = 0; i < rooted.strands.size(); ++i) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : rooted.strands[i].points) pts.emplace_back(p[0], p[1], p[2]);
    Strand r;
    for (const auto& p : strands::ResampleByArcLength(pts, o.smoothing.control_points))
      r.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    result.final_strands.push_back(std::move(r));
    result.extrapolated_root_m.push_back(rooted.extrapolated_root_m[i]);
  }
  result.final_strands = to_rig(std::move(result.final_strands));
  sum.final_strands = result.final_strands.size();
  sum.final_points = CountPoints(result.final_strands);

  // Outputs.
  if (!report(0.95, "writing the outputs")) return cancelled_status;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return IoError("cannot create " + out_dir.string() + ": " + ec.message());
  StrandAnnotations out2d;
  out2d.session = fs::weakly_canonical(session).filename().string();
  StrandSet set;
  json connections = json::array();
  std::vector<StrandRecord> lifted, connected, smoothed, final_records;
  PointCloud hair_cloud;
  for (View& v : views) {
    const std::string n = std::to_string(v.station_id);
    HAIR_RETURN_IF_ERROR(WriteMask(out_dir / ("mask-" + n + ".png"), v.segmentation.mask));
    HAIR_RETURN_IF_ERROR(WriteColor(out_dir / ("overlay-mask-" + n + ".png"), DrawMaskOverlay(v.photo, v.segmentation.mask, o.overlay_width_px)));
    HAIR_RETURN_IF_ERROR(WriteColor(out_dir / ("overlay-strands-" + n + ".png"), DrawStrandsOverlay(v.photo, v.strands_2d, o.overlay_width_px)));
    out2d.views.push_back(AnnotationViewOf(v));
    const std::string& src = v.report.source_2d;
    for (auto& rec : Records(to_rig(v.lifted.strands), v.station_id, src)) lifted.push_back(std::move(rec));
    const std::vector<Strand> connected_rig = to_rig(v.connected.strands);
    for (size_t i = 0; i < v.connected.strands.size(); ++i)
      connected.push_back({int(i), v.station_id, v.connected.sources[i].size() > 1 ? src + "+connected" : src, connected_rig[i]});
    for (auto& rec : Records(to_rig(v.smoothed.strands), v.station_id, src + "+smoothed")) smoothed.push_back(std::move(rec));
    json made = json::array();
    for (const strands::Connection& c : v.connected.connections)
      made.push_back({{"from", c.from}, {"to", c.to}, {"weight", c.weight}, {"gap_m", c.gap_m}, {"angle_deg", c.angle_deg}});
    connections.push_back({{"station", v.station_id}, {"pieces", v.lifted.strands.size()}, {"connections", made}});
    for (const auto& p : v.hair.points_rig) hair_cloud.points.push_back((rig_from_subject * p.cast<double>()).cast<float>());
    sum.views.push_back(v.report);
  }
  for (size_t i = 0; i < result.final_strands.size(); ++i) {
    std::string prov = "merged from";
    for (const auto& s : merged.sources[rooted.source[i]])
      prov += " " + std::to_string(views[size_t(s.view)].station_id) + ":" + std::to_string(s.index);
    const strands::RootOutcome root = rooted.outcome[i];
    if (root == strands::RootOutcome::kExtended) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), "; root extended %.1f mm onto the scalp (extrapolated)", result.extrapolated_root_m[i] * 1e3);
      prov += buf;
    } else {
      prov += std::string("; root ") + strands::RootOutcomeName(root);
    }
    final_records.push_back({int(i), 0, prov, result.final_strands[i], result.extrapolated_root_m[i]});
  }
  set.stages = {{"lifted", lifted}, {"connected", connected}, {"smoothed", smoothed}, {"final", final_records}};
  HAIR_RETURN_IF_ERROR(WriteStrandAnnotations(out_dir / "strands2d.json", out2d));
  HAIR_RETURN_IF_ERROR(WritePly(out_dir / "hair_cloud.ply", hair_cloud));
  // The skull into the rig frame (an ellipsoid's semi-axes stay along the subject frame's axes).
  result.subject_from_rig = subject_from_rig;
  for (strands::Sphere* sp : {&result.skull.thesis, &result.skull.robust}) sp->centre_m = rig_from_subject * sp->centre_m;
  if (result.skull.ellipsoid) result.skull.ellipsoid->centre_m = rig_from_subject * result.skull.ellipsoid->centre_m;
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(out_dir / "skull.json", SkullJson(result.skull, subject_from_rig).dump(2) + "\n"));
  HAIR_RETURN_IF_ERROR(WriteStrandsJson(out_dir / "strands.json", set));
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(out_dir / "connections.json", json{{"stage", "lifted"}, {"views", connections}}.dump(1) + "\n"));
  HAIR_RETURN_IF_ERROR(WriteHairFile(out_dir / "strands.hair", HairFile::FromStrands(result.final_strands, "hair-strands, metres, rig frame")));

  sum.termination = result.final_strands.empty() ? Termination::kNoConvergence : Termination::kConverged;
  sum.message = result.final_strands.empty() ? "no strand survived to the end" : "every view went through stages 1-8";
  sum.time_s = total.ElapsedS();
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(out_dir / "strands_summary.json", StrandSummaryJson(result, o) + "\n"));
  return result;
}

std::string StrandSummaryJson(const StrandSessionResult& r, const StrandSessionOptions& o) {
  const StrandSessionSummary& s = r.summary;
  json views = json::array();
  for (const StrandViewReport& v : s.views) {
    json t6 = json::array();
    for (const auto& row : v.table6) t6.push_back({{"keep_one_in", row[0]}, {"cloud_points", row[1]}, {"strands", row[2]}, {"points", row[3]}});
    views.push_back({{"station", v.station_id},
                     {"table3", {{"cloud_points", v.cloud_points}, {"hair_pixels", v.hair_pixels}, {"hair_points", v.hair_points}}},
                     {"table4",
                      {{"strands_2d", v.strands_2d},
                       {"points_2d", v.points_2d},
                       {"strands_3d", v.strands_3d},
                       {"points_3d", v.points_3d},
                       {"fallback_points", v.fallback_points}}},
                     {"table5", {{"before", v.strands_before_connection}, {"after", v.strands_after_connection}, {"connections", v.connections}}},
                     {"table6", t6},
                     {"source_2d", v.source_2d},
                     {"times_s",
                      {{"segment", v.segment_s},
                       {"orientation", v.orientation_s},
                       {"trace", v.trace_s},
                       {"lift", v.lift_s},
                       {"connect", v.connect_s},
                       {"smooth", v.smooth_s}}},
                     {"notes", v.notes}});
  }
  return json{{"termination", TerminationName(s.termination)},
              {"message", s.message},
              {"time_s", s.time_s},
              {"segmentation", SegmentationMethodName(o.segmentation)},
              {"annotations", o.annotations.string()},
              {"views", views},
              {"skipped", s.skipped},
              {"skull", SkullJson(r.skull, r.subject_from_rig)},
              {"merge", s.merge.BriefReport()},
              {"roots",
               {{"summary", s.roots.BriefReport()},
                {"path", strands::RootPathName(o.roots.path)},
                {"strands_in", s.roots.strands_in},
                {"on_scalp", s.roots.on_scalp},
                {"extended", s.roots.extended},
                {"trimmed", s.roots.trimmed},
                {"too_far", s.roots.too_far},
                {"turned_away", s.roots.turned_away},
                {"inside", s.roots.inside},
                {"dropped", s.roots.dropped},
                {"median_extension_m", s.roots.median_extension_m}}},
              {"final_strands", s.final_strands},
              {"final_points", s.final_points}}
      .dump(2);
}

}  // namespace hair::pipeline
