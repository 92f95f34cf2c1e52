#include "server/pipeline/report_session.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "common/codec/image_codec.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/io/strands_json.h"
#include "server/calib/dslr_map.h"
#include "server/export/overlay.h"
#include "server/export/render_images.h"
#include "server/export/report_html.h"
#include "server/export/report_images.h"
#include "server/pipeline/strand_session.h"
#include "server/pipeline/truth_scores.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Status ReportOptions::Validate() const {
  if (image_width_px < 64 || image_width_px > 8000)
    return InvalidArgument("ReportOptions.image_width_px is " + std::to_string(image_width_px) + "; expected 64..8000");
  if (cloud_points < 100 || cloud_points > 500000)
    return InvalidArgument("ReportOptions.cloud_points is " + std::to_string(cloud_points) + "; expected 100..500000");
  if (jpeg_quality < 30 || jpeg_quality > 100)
    return InvalidArgument("ReportOptions.jpeg_quality is " + std::to_string(jpeg_quality) + "; expected 30..100");
  if (overlay_width_px < 64 || overlay_width_px > 8000)
    return InvalidArgument("ReportOptions.overlay_width_px is " + std::to_string(overlay_width_px) + "; expected 64..8000");
  return Status::Ok();
}

std::string ReportSummary::BriefReport() const {
  char line[200];
  std::snprintf(line, sizeof line, ": report.html %.2f MB, %zu sections, %zu images", double(bytes) / 1e6, sections.size(), images);
  std::string s = StageSummary::BriefReport() + line;
  if (!missing.empty()) s += ", " + std::to_string(missing.size()) + " inputs missing";
  return s;
}

namespace {

std::string Fmt(double v, int decimals = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// A JSON value as a table cell: numbers with sensible decimals, strings as they are.
std::string Cell(const json& v, int decimals = 3) {
  if (v.is_null()) return "";
  if (v.is_number_integer() || v.is_number_unsigned()) return std::to_string(v.get<long long>());
  if (v.is_number()) return Fmt(v.get<double>(), decimals);
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// A JSON file, or null when it does not exist; an unreadable or broken file is an error naming it.
Result<json> ReadOptionalJson(const fs::path& path) {
  if (!fs::exists(path)) return json();
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return DataLoss(path.string() + ": not JSON");
  return j;
}

Result<ReportImage> JpegOf(const ColorImage& image, const ReportOptions& o, std::string caption) {
  HAIR_ASSIGN_OR_RETURN(Bytes jpeg, EncodeColorJpeg(ShrinkImage(image, o.image_width_px), o.jpeg_quality));
  return ReportImage{std::move(caption), "image/jpeg", std::move(jpeg)};
}

// An image file of the folder, shrunk and re-encoded as JPEG; nullopt-like empty data when absent.
Result<ReportImage> JpegOfFile(const fs::path& path, const ReportOptions& o, std::string caption) {
  HAIR_ASSIGN_OR_RETURN(Bytes bytes, ReadFileBytes(path));
  auto image = DecodeColor(bytes);
  if (!image.ok()) return image.status().WithContext(path.string());
  return JpegOf(*image, o, std::move(caption));
}

// The strands of one view projected into its DSLR photo, in photo pixels: pieces of consecutive
// points that project (points behind the camera or outside the photo split a strand).
std::vector<strands::Strand2d> ProjectStrands(const StationCalibration& station, const std::vector<Strand>& strands) {
  std::vector<strands::Strand2d> out;
  const RigidTransform station_from_rig = station.rig_from_station.Inverse();
  for (const Strand& s : strands) {
    strands::Strand2d piece;
    for (const auto& p : s.points) {
      auto px = calib::ProjectToDslr(station, station_from_rig * Eigen::Vector3d(p[0], p[1], p[2]));
      const bool inside = px && px->x() >= 0 && px->y() >= 0 && px->x() < station.dslr.width && px->y() < station.dslr.height;
      if (inside) {
        piece.points.push_back(*px);
      } else if (!piece.points.empty()) {
        if (piece.points.size() >= 2) out.push_back(std::move(piece));
        piece = {};
      }
    }
    if (piece.points.size() >= 2) out.push_back(std::move(piece));
  }
  return out;
}

// The mask's bounding box grown by a quarter of its size on each side (at least a fifth of the
// photo wide), as fractions of the photo: x0, y0, x1, y1. The whole photo for an empty mask.
std::array<double, 4> HairCloseUp(const std::vector<uint8_t>& mask, int width, int height) {
  int x0 = width, y0 = height, x1 = -1, y1 = -1;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      if (mask[size_t(y) * width + x]) x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  if (x1 < 0) return {0, 0, 1, 1};
  double w = std::max(x1 - x0 + 1, width / 5), h = std::max(y1 - y0 + 1, height / 5);
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  w *= 1.5, h *= 1.5;
  return {std::max(0.0, (cx - w / 2) / width), std::max(0.0, (cy - h / 2) / height), std::min(1.0, (cx + w / 2) / width),
          std::min(1.0, (cy + h / 2) / height)};
}

ColorImage CloseUp(const ColorImage& image, const std::array<double, 4>& f) {
  const int x0 = int(f[0] * image.width), y0 = int(f[1] * image.height);
  return CropImage(image, x0, y0, int(f[2] * image.width) - x0, int(f[3] * image.height) - y0);
}

// A small mask brought to width x height (nearest).
strands::Mask Upscaled(const GrayMask& m, int width, int height) {
  strands::Mask out(width, height);
  for (int y = 0; y < height; ++y) {
    const int sy = std::min(m.height - 1, int((y + 0.5) * m.height / height));
    for (int x = 0; x < width; ++x) out.at(x, y) = m.data[size_t(sy) * m.width + std::min(m.width - 1, int((x + 0.5) * m.width / width))];
  }
  return out;
}

struct Inputs {
  json strand_summary, fusion, summary, accuracy, render, export_json;
  StrandSet strands;
  RigCalibration rig;
  SessionManifest manifest;
  std::string session_name;
};

// Per station: photo, mask overlay, 2D strands, lifted strands (also written as overlay-lifted-N.png), render.
Result<ReportSection> StationsSection(const ReportOptions& o, const fs::path& session_dir, const fs::path& dir, const Inputs& in,
                                      const StageProgress& progress, std::vector<std::string>* missing, size_t* images) {
  ReportSection sec{"stations", "Stations", {}, {}, {}, {}, false, {}};
  sec.paragraphs.push_back(
      "Per station: the DSLR photo; the hair mask tinted on it; the 2D strands traced in it; the lifted 3D strands projected back through the "
      "calibration's DSLR model; and Blender's render from the station's camera, with the IoU of its hair silhouette against the view's mask.");
  const auto* lifted = in.strands.Stage("lifted");
  const auto* final_stage = in.strands.Stage("final");
  if (!lifted) sec.missing.push_back("strands.json has no \"lifted\" stage: the final strands are projected instead.");
  std::map<int, json> render_views, accuracy_renders, views;
  if (in.render.is_object() && in.render.contains("stations"))
    for (const json& r : in.render["stations"]) render_views[r.value("station", 0)] = r;
  if (in.accuracy.is_object() && in.accuracy.contains("renders"))
    for (const json& r : in.accuracy["renders"]) accuracy_renders[r.value("station", 0)] = r;
  if (in.strand_summary.contains("views"))
    for (const json& v : in.strand_summary["views"]) views[v.value("station", 0)] = v;
  bool any_render = false;
  const size_t n_stations = in.manifest.stations.size();
  for (size_t i = 0; i < n_stations; ++i) {
    const int id = in.manifest.stations[i].station_id;
    const std::string n = std::to_string(id);
    if (!ReportProgress(progress, 0.05 + 0.7 * double(i) / double(std::max<size_t>(n_stations, 1)), "station " + n))
      return Cancelled("the report was cancelled at station " + n);
    ReportGroup g;
    g.title = "Station " + n;
    const StationCalibration* station = in.rig.Station(id);
    const fs::path photo_path = session_dir / StationFolder(id) / "dslr.jpg";
    if (!fs::exists(photo_path)) {
      g.notes.push_back("no DSLR photo (" + StationFolder(id) + "/dslr.jpg): the station is missing from the session");
      missing->push_back(StationFolder(id) + "/dslr.jpg");
      sec.groups.push_back(std::move(g));
      continue;
    }
    if (auto v = views.find(id); v != views.end()) {
      const json& t3 = v->second["table3"];
      const json& t4 = v->second["table4"];
      const json& t5 = v->second["table5"];
      g.notes.push_back(Cell(t3["hair_pixels"]) + " hair pixels, " + Cell(t4["strands_2d"]) + " 2D strands, " + Cell(t4["strands_3d"]) +
                        " lifted pieces, " + Cell(t5["before"]) + " -> " + Cell(t5["after"]) + " strands after connection");
      for (const json& note : v->second.value("notes", json::array())) g.notes.push_back(Cell(note));
    }
    HAIR_ASSIGN_OR_RETURN(Bytes photo_bytes, ReadFileBytes(photo_path));
    auto photo = DecodeColor(photo_bytes);
    if (!photo.ok()) return photo.status().WithContext(photo_path.string());
    // The hair's close-up: the mask's bounding box with a margin, as fractions of the photo.
    std::array<double, 4> close = {0, 0, 1, 1};  // x0, y0, x1, y1
    const fs::path mask_path = dir / ("mask-" + n + ".png");
    if (fs::exists(mask_path)) {
      HAIR_ASSIGN_OR_RETURN(Bytes mbytes, ReadFileBytes(mask_path));
      int mw = 0, mh = 0;
      auto m = DecodeGray(mbytes, &mw, &mh);
      if (!m.ok()) return m.status().WithContext(mask_path.string());
      close = HairCloseUp(*m, mw, mh);
    }
    const std::string close_note = close == std::array<double, 4>{0, 0, 1, 1} ? "" : " (close-up of the hair)";
    HAIR_ASSIGN_OR_RETURN(ReportImage photo_im,
                          JpegOf(*photo, o, "DSLR photo, " + std::to_string(photo->width) + "x" + std::to_string(photo->height)));
    g.images.push_back(std::move(photo_im));

    // The render beside the photo, then its silhouette tinted on the photo.
    fs::path render = dir / ("render_station-" + n + ".png");
    if (fs::exists(render)) {
      any_render = true;
      std::string iou;
      if (auto r = render_views.find(id); r != render_views.end() && r->second.contains("iou"))
        iou += "silhouette IoU " + Cell(r->second["iou"]) + " against mask-" + n + ".png";
      if (auto r = accuracy_renders.find(id); r != accuracy_renders.end())
        iou += (iou.empty() ? "IoU " : ", ") + Cell(r->second["iou"]) + " against the true mask";
      HAIR_ASSIGN_OR_RETURN(ReportImage im,
                            JpegOfFile(render, o, "Blender render from station " + n + "'s camera" + (iou.empty() ? "" : "; " + iou)));
      g.images.push_back(std::move(im));
      fs::path sil_path = dir / ("render_silhouette-" + n + ".png");
      if (!fs::exists(sil_path)) sil_path = render;
      auto sil = ReadAlphaMask(sil_path);
      if (sil.ok()) {
        const strands::Mask big = Upscaled(*sil, photo->width, photo->height);
        HAIR_ASSIGN_OR_RETURN(ColorImage on_photo, TintMask(*photo, big.data, big.width, big.height, {40, 220, 255}));
        HAIR_ASSIGN_OR_RETURN(ReportImage over, JpegOf(CloseUp(on_photo, close), o, "the render's hair silhouette (cyan) on the photo" + close_note));
        g.images.push_back(std::move(over));
      } else {
        g.notes.push_back("the render has no alpha silhouette: " + sil.status().message());
      }
    } else {
      g.notes.push_back("no render (render_station-" + n + ".png): the render stage did not run");
      missing->push_back("render_station-" + n + ".png");
    }

    for (const auto& [file, caption, crop] :
         std::vector<std::tuple<std::string, std::string, bool>>{{"overlay-mask-" + n + ".png", "hair mask (magenta, yellow outline)", false},
                                                                 {"overlay-strands-" + n + ".png", "2D strands" + close_note, true}}) {
      if (!fs::exists(dir / file)) {
        g.notes.push_back(file + " is missing");
        missing->push_back(file);
        continue;
      }
      HAIR_ASSIGN_OR_RETURN(Bytes bytes, ReadFileBytes(dir / file));
      auto image = DecodeColor(bytes);
      if (!image.ok()) return image.status().WithContext((dir / file).string());
      HAIR_ASSIGN_OR_RETURN(ReportImage im, JpegOf(crop ? CloseUp(*image, close) : *image, o, caption));
      g.images.push_back(std::move(im));
    }
    if (station) {
      std::vector<Strand> mine;
      const auto* recs = lifted ? lifted : final_stage;
      if (recs)
        for (const auto& r : *recs)
          if (!lifted || r.view == id) mine.push_back(r.strand);
      const std::vector<strands::Strand2d> projected = ProjectStrands(*station, mine);
      HAIR_ASSIGN_OR_RETURN(ColorImage overlay, DrawStrandsOverlay(*photo, projected, o.overlay_width_px));
      HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeColorPng(overlay));
      HAIR_RETURN_IF_ERROR(WriteFileAtomic(dir / ("overlay-lifted-" + n + ".png"), png));
      HAIR_ASSIGN_OR_RETURN(ReportImage im, JpegOf(CloseUp(overlay, close), o,
                                                   std::string(lifted ? "lifted" : "final") +
                                                       " 3D strands reprojected through the DSLR model: " + std::to_string(mine.size()) +
                                                       " strands, " + std::to_string(projected.size()) + " pieces in the photo" + close_note));
      g.images.push_back(std::move(im));
    } else {
      g.notes.push_back("the calibration has no station " + n + ": no reprojection");
      missing->push_back("station " + n + " in the calibration");
    }
    *images += g.images.size();
    sec.groups.push_back(std::move(g));
  }
  if (!any_render) sec.missing.push_back("No render: the folder has no render_station-N.png (the render stage did not run or failed).");
  return sec;
}

Result<ReportSection> CloudSection(const ReportOptions& o, const fs::path& dir, const Inputs& in, ReportPage* page, size_t* images) {
  ReportSection sec{"cloud", "Fused cloud", {}, {}, {}, {}, true, {}};
  HAIR_ASSIGN_OR_RETURN(PlyData ply, ReadPly(dir / "fused.ply"));
  const RigidTransform subject_from_rig = SubjectFromRig(in.rig);
  PointCloud all = ply.cloud;
  MoveCloud(subject_from_rig, &all);
  const size_t n = all.points.size(), keep = std::min(n, size_t(o.cloud_points));
  const bool coloured = all.colors.size() == n;
  for (size_t k = 0; k < keep; ++k) {
    const size_t i = keep == n ? k : size_t(double(k) * double(n) / double(keep));
    page->cloud_points.push_back(all.points[i]);
    if (coloured) page->cloud_colors.push_back(all.colors[i]);
  }
  std::string line = "fused.ply: " + std::to_string(n) + " points, " + std::to_string(keep) + " of them in the viewer (subject frame, +Y up).";
  if (in.fusion.is_object()) line += " Fusion: " + Cell(in.fusion.value("decision", json("")));
  sec.paragraphs.push_back(line);
  // Static views for printing: from the front (station 1's side, +Z) and from the left (+X).
  const Eigen::Matrix3d front = Eigen::Vector3d(1, -1, -1).asDiagonal();
  Eigen::Matrix3d side;
  side << 0, 0, -1, 0, -1, 0, -1, 0, 0;
  for (const auto& [view, caption] :
       std::vector<std::pair<Eigen::Matrix3d, std::string>>{{front, "from the front (+Z)"}, {side, "from the side (+X)"}}) {
    HAIR_ASSIGN_OR_RETURN(ColorImage im, DrawCloudView(all, view, 800, 640));
    HAIR_ASSIGN_OR_RETURN(ReportImage r, JpegOf(im, o, "fused cloud, all " + std::to_string(n) + " points, " + caption));
    sec.images.push_back(std::move(r));
  }
  *images += sec.images.size();
  return sec;
}

ReportSection TablesSection(const Inputs& in) {
  ReportSection sec{"tables", "Thesis Tables 3-6", {}, {}, {}, {}, false, {}};
  const json& s = in.strand_summary;
  sec.paragraphs.push_back("From strands_summary.json: segmentation " + Cell(s.value("segmentation", json(""))) + ", " +
                           Cell(s.value("final_strands", json(0))) + " final strands of " + Cell(s.value("final_points", json(0))) +
                           " points; merge: " + Cell(s.value("merge", json(""))));
  ReportTable t3{"Table 3: hair pixels and points per view", {"station", "hair pixels (DSLR)", "hair points", "cloud points"}, {}};
  ReportTable t4{"Table 4: strands and points per view, 2D and lifted",
                 {"station", "2D strands", "2D points", "3D strands", "3D points", "fallback points"},
                 {}};
  ReportTable t5{"Table 5: strands before and after the connection analysis", {"station", "before", "after", "connections"}, {}};
  ReportTable t6{"Table 6: lifting from a thinned cloud (strands / points)", {"station"}, {}};
  ReportTable tt{"Time per view, s", {"station", "segment", "orientation", "trace", "lift", "connect", "smooth"}, {}};
  bool t6_header = false;
  for (const json& v : s.value("views", json::array())) {
    const std::string st = Cell(v["station"]);
    const json &a = v["table3"], &b = v["table4"], &c = v["table5"], &times = v["times_s"];
    t3.rows.push_back({st, Cell(a["hair_pixels"]), Cell(a["hair_points"]), Cell(a["cloud_points"])});
    t4.rows.push_back({st, Cell(b["strands_2d"]), Cell(b["points_2d"]), Cell(b["strands_3d"]), Cell(b["points_3d"]), Cell(b["fallback_points"])});
    t5.rows.push_back({st, Cell(c["before"]), Cell(c["after"]), Cell(c["connections"])});
    std::vector<std::string> row{st};
    for (const json& k : v.value("table6", json::array())) {
      if (!t6_header) t6.header.push_back("1/" + Cell(k["keep_one_in"]) + " of the cloud");
      row.push_back(Cell(k["strands"]) + " / " + Cell(k["points"]) + " (" + Cell(k["cloud_points"]) + " pts)");
    }
    t6_header = true;
    t6.rows.push_back(row);
    if (times.is_object())
      tt.rows.push_back({st, Cell(times["segment"], 2), Cell(times["orientation"], 2), Cell(times["trace"], 2), Cell(times["lift"], 2),
                         Cell(times["connect"], 2), Cell(times["smooth"], 2)});
  }
  sec.tables = {t3, t4, t5, t6, tt};
  return sec;
}

// A stage summary's scalar fields as "key: value; ..." (nested objects and arrays left out).
std::string Scalars(const json& j, size_t max_fields = 14) {
  std::string out;
  size_t k = 0;
  if (!j.is_object()) return Cell(j);
  for (auto it = j.begin(); it != j.end() && k < max_fields; ++it) {
    if (it.value().is_structured()) continue;
    if (it.key() == "termination" || it.key() == "message" || it.key() == "time_s") continue;
    out += (k++ ? "; " : "") + it.key() + ": " + Cell(it.value());
  }
  return out;
}

ReportSection StagesSection(const Inputs& in, std::vector<std::string>* missing) {
  ReportSection sec{"stages", "Stages", {}, {}, {}, {}, false, {}};
  ReportTable t{"", {"stage", "reused", "time, s", "termination", "message", "summary"}, {}};
  if (in.summary.is_object() && in.summary.contains("stages")) {
    t.caption = "From summary.json (hair-reconstruct)";
    for (const json& s : in.summary["stages"]) {
      const json sum = s.value("summary", json::object());
      std::string brief = sum.is_object() && sum.contains("summary") && sum["summary"].is_string() ? sum["summary"].get<std::string>() : Scalars(sum);
      t.rows.push_back({Cell(s.value("name", json(""))), Cell(s.value("reused", json(false))), Cell(s.value("time_s", json(0.0)), 2),
                        Cell(s.value("termination", json(""))), Cell(s.value("message", json(""))), brief});
    }
    if (in.summary.contains("time_s")) sec.paragraphs.push_back("Whole reconstruction: " + Cell(in.summary["time_s"], 1) + " s.");
  } else {
    t.caption = "From each stage's JSON file (no summary.json: hair-reconstruct did not write one)";
    missing->push_back("summary.json");
    sec.missing.push_back("No summary.json: the stages are read from their own files; reuse is unknown.");
    const std::vector<std::pair<std::string, const json*>> stages{{"fusion (fusion.json)", &in.fusion},
                                                                  {"strands (strands_summary.json)", &in.strand_summary},
                                                                  {"export (export.json)", &in.export_json},
                                                                  {"render (render.json)", &in.render},
                                                                  {"accuracy (accuracy.json)", &in.accuracy}};
    for (const auto& [name, j] : stages) {
      if (!j->is_object()) {
        t.rows.push_back({name, "", "", "not run", "the file is missing", ""});
        continue;
      }
      const json time = j->contains("time_s") ? (*j)["time_s"] : j->value("total_s", json());
      t.rows.push_back({name, "", Cell(time, 2), Cell(j->value("termination", json(j->contains("decision") ? "converged" : ""))),
                        Cell(j->value("message", j->value("decision", json("")))),
                        j->contains("summary") && (*j)["summary"].is_string() ? (*j)["summary"].get<std::string>() : Scalars(*j)});
    }
  }
  sec.tables.push_back(t);
  return sec;
}

ReportSection AccuracySection(const Inputs& in) {
  ReportSection sec{"accuracy", "Accuracy against the truth", {}, {}, {}, {}, false, {}};
  const json& a = in.accuracy;
  if (!a.is_object()) {
    sec.missing.push_back("No accuracy.json: the session has no simulator truth, or the accuracy stage did not run.");
    return sec;
  }
  sec.paragraphs.push_back(Cell(a.value("summary", json(""))));
  if (a.contains("cloud")) {
    const json& c = a["cloud"];
    sec.tables.push_back({"Fused cloud to the true surface, mm",
                          {"points", "mean", "RMS", "median", "p95", "max", "outliers"},
                          {{Cell(c["points"]), Cell(c["mean_mm"]), Cell(c["rms_mm"]), Cell(c["median_mm"]), Cell(c["p95_mm"]), Cell(c["max_mm"]),
                            Cell(c["outliers"])}}});
  }
  if (a.contains("skull")) {
    ReportTable t{"Skull against the true head (true radius " + Fmt(a["skull"].value("truth_radius_m", 0.0) * 1e3, 1) + " mm)",
                  {"fit", "centre error, mm", "radius error, mm"},
                  {}};
    for (const char* fit : {"thesis", "robust", "scalp", "ellipsoid"})
      if (a["skull"].contains(fit)) t.rows.push_back({fit, Cell(a["skull"][fit]["centre_error_mm"], 1), Cell(a["skull"][fit]["radius_error_mm"], 1)});
    sec.tables.push_back(t);
  }
  // The strands as written, and without the roots the roots stage extrapolated onto the scalp.
  for (const char* key : {"strands", "strands_observed"}) {
    if (!a.contains(key)) continue;
    const json& st = a[key];
    ReportTable t{"Strands (" + Cell(st.value("estimate", json(""))) + ") against the true strands: oriented-point precision / recall / F1",
                  {"against", "threshold", "precision", "recall", "F1"},
                  {}};
    for (const char* which : {"all", "visible"}) {
      if (!st.contains(which)) continue;
      for (const json& s : st[which]["scores"])
        t.rows.push_back({std::string(which) + " true points", Cell(s["distance_mm"], 0) + " mm, " + Cell(s["angle_deg"], 0) + "°",
                          Cell(s["precision"]), Cell(s["recall"]), Cell(s["f1"])});
    }
    sec.tables.push_back(t);
  }
  for (const auto& [key, caption] : std::vector<std::pair<std::string, std::string>>{
           {"masks", "Hair masks (mask-N.png) against the true DSLR hair mask"}, {"renders", "Render silhouettes against the true DSLR hair mask"}}) {
    ReportTable t{caption, {"station", "IoU", "precision", "recall"}, {}};
    for (const json& m : a.value(key, json::array())) t.rows.push_back({Cell(m["station"]), Cell(m["iou"]), Cell(m["precision"]), Cell(m["recall"])});
    if (!t.rows.empty()) sec.tables.push_back(t);
  }
  if (a.value("renders", json::array()).empty())
    sec.missing.push_back("No render was scored: the folder had no render_station-N.png when the accuracy stage ran.");
  if (a.contains("connections")) {
    const json& c = a["connections"];
    ReportTable t{"Connection analysis against the true strands", {"station", "pieces", "made", "right share", "should be made", "missed share"}, {}};
    for (const json& v : c["views"])
      t.rows.push_back({Cell(v["station"]), Cell(v["pieces"]), Cell(v["made"]), Cell(v["right_share"]), Cell(v["should"]), Cell(v["missed_share"])});
    t.rows.push_back({"all", "", Cell(c["made"]), Cell(c["right_share"]), Cell(c["should"]), Cell(c["missed_share"])});
    sec.tables.push_back(t);
  }
  for (const json& m : a.value("missing", json::array())) sec.missing.push_back("accuracy: not measured: " + Cell(m));
  return sec;
}

Result<Inputs> LoadInputs(const fs::path& session_dir, const fs::path& calibration, const fs::path& dir) {
  Inputs in;
  for (const char* required : {"strands.json", "strands_summary.json", "fused.ply"})
    if (!fs::exists(dir / required))
      return NotFound((dir / required).string() +
                      ": missing; the report needs the fusion (fused.ply) and strand (strands.json, strands_summary.json) outputs");
  HAIR_ASSIGN_OR_RETURN(in.strand_summary, ReadOptionalJson(dir / "strands_summary.json"));
  HAIR_ASSIGN_OR_RETURN(in.fusion, ReadOptionalJson(dir / "fusion.json"));
  HAIR_ASSIGN_OR_RETURN(in.summary, ReadOptionalJson(dir / "summary.json"));
  HAIR_ASSIGN_OR_RETURN(in.accuracy, ReadOptionalJson(dir / "accuracy.json"));
  HAIR_ASSIGN_OR_RETURN(in.render, ReadOptionalJson(dir / "render.json"));
  HAIR_ASSIGN_OR_RETURN(in.export_json, ReadOptionalJson(dir / "export.json"));
  HAIR_ASSIGN_OR_RETURN(in.strands, ReadStrandsJson(dir / "strands.json"));
  HAIR_ASSIGN_OR_RETURN(in.rig, ReadRigCalibration(calibration));
  HAIR_ASSIGN_OR_RETURN(in.manifest, ReadManifest(session_dir));
  in.session_name = session_dir.filename().empty() ? session_dir.parent_path().filename().string() : session_dir.filename().string();
  return in;
}

}  // namespace

Result<ReportResult> WriteReportHtml(const ReportOptions& options, const fs::path& session_dir, const fs::path& calibration,
                                     const fs::path& recon_dir, const StageProgress& progress) {
  HAIR_RETURN_IF_ERROR(options.Validate());
  Stopwatch sw;
  if (!ReportProgress(progress, 0.0, "reading the reconstruction")) return Cancelled("the report was cancelled before it started");
  HAIR_ASSIGN_OR_RETURN(Inputs in, LoadInputs(session_dir, calibration, recon_dir));
  ReportResult result;
  ReportSummary& s = result.summary;
  ReportPage page;
  page.title = "Hair reconstruction: " + in.session_name;
  page.lead.push_back("Session " + in.session_name + ", " + std::to_string(in.manifest.stations.size()) + " stations, " +
                      (in.manifest.source == "simulator" ? "simulated" : "captured on the rig") +
                      (in.manifest.created_utc.empty() ? "" : " at " + in.manifest.created_utc) + "; calibration " +
                      (in.rig.source.empty() ? calibration.filename().string() : in.rig.source) + ".");
  page.lead.push_back(Cell(in.strand_summary.value("final_strands", json(0))) + " final strands of " +
                      Cell(in.strand_summary.value("final_points", json(0))) +
                      " points; strand stage: " + Cell(in.strand_summary.value("message", json(""))) + ".");
  if (in.accuracy.is_object()) page.lead.push_back("Accuracy: " + Cell(in.accuracy.value("summary", json(""))));
  HAIR_ASSIGN_OR_RETURN(ReportSection stations, StationsSection(options, session_dir, recon_dir, in, progress, &s.missing, &s.images));
  page.sections.push_back(std::move(stations));
  if (!ReportProgress(progress, 0.8, "the fused cloud")) return Cancelled("the report was cancelled at the fused cloud");
  HAIR_ASSIGN_OR_RETURN(ReportSection cloud, CloudSection(options, recon_dir, in, &page, &s.images));
  page.sections.push_back(std::move(cloud));
  page.sections.push_back(TablesSection(in));
  page.sections.push_back(StagesSection(in, &s.missing));
  page.sections.push_back(AccuracySection(in));
  if (!in.accuracy.is_object()) s.missing.push_back("accuracy.json");
  if (!in.render.is_object()) s.missing.push_back("render.json");
  for (const auto& sec : page.sections) s.sections.push_back(sec.title);
  if (!ReportProgress(progress, 0.95, "writing report.html")) return Cancelled("the report was cancelled before writing");
  const std::string html = ReportHtml(page);
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(recon_dir / "report.html", html));
  s.bytes = html.size();
  s.termination = Termination::kConverged;
  s.message = s.missing.empty() ? "every input was found" : "written; missing: " + [&] {
    std::string m;
    for (size_t i = 0; i < s.missing.size(); ++i) m += (i ? ", " : "") + s.missing[i];
    return m;
  }();
  s.time_s = sw.ElapsedS();
  ReportProgress(progress, 1.0, "report.html written");
  return result;
}

std::string ReportSummaryJson(const ReportResult& result) {
  const ReportSummary& s = result.summary;
  return json{{"termination", TerminationName(s.termination)},
              {"message", s.message},
              {"time_s", s.time_s},
              {"bytes", s.bytes},
              {"images", s.images},
              {"sections", s.sections},
              {"missing", s.missing},
              {"summary", s.BriefReport()}}
      .dump(2);
}

}  // namespace hair::pipeline
