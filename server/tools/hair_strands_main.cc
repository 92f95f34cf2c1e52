// hair-strands: the strand pipeline's stages (thesis ch. 4) on a session or a single photo.
//   hair-strands segment --image PHOTO [--box X,Y,W,H] [--method thesis|default] --out MASK.png
//                [--overlay OUT.png] [--face-cascade FILE] [--json]
//   hair-strands trace --image PHOTO [--mask MASK.png | --whole-image] --out strands2d.json
//                [--overlay OUT.png] [--scalp X,Y] [--station N] [--json]
//   hair-strands run --session S --calibration RIG --fused DIR --out DIR [--annotations FILE]
//                [--segmentation thesis|default] [--threads N] [--root-path flow|curve] [--json]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/codec/image_codec.h"
#include "common/core/logging.h"
#include "common/io/file_util.h"
#include "common/io/strand_annotations.h"
#include "server/export/overlay.h"
#include "server/hair/orientation.h"
#include "server/hair/segmentation.h"
#include "server/hair/trace2d.h"
#include "server/pipeline/fuse_session.h"
#include "server/pipeline/strand_session.h"
#include "server/tools/tool_output.h"

using nlohmann::json;
namespace strands = hair::strands;

namespace {

bool g_json = false;

int Fail(const hair::Status& s) { return hair::tools::ReportFailure("hair-strands", s, g_json); }

json BoxJson(const strands::PixelBox& b) { return json{{"x", b.x}, {"y", b.y}, {"width", b.width}, {"height", b.height}}; }

// --box X,Y,W,H in photo pixels.
hair::Result<strands::PixelBox> ParseBox(const std::string& arg) {
  std::string text = arg;
  for (char& c : text)
    if (c == ',') c = ' ';
  std::istringstream in(text);
  strands::PixelBox b;
  if (!(in >> b.x >> b.y >> b.width >> b.height) || !(in >> std::ws).eof())
    return hair::InvalidArgument("--box '" + arg + "': expected X,Y,W,H, four integers in photo pixels");
  if (b.width <= 0 || b.height <= 0) return hair::InvalidArgument("--box '" + arg + "': width and height must be > 0");
  return b;
}

hair::Result<hair::ColorImage> ReadPhoto(const std::string& path) {
  HAIR_ASSIGN_OR_RETURN(auto bytes, hair::ReadFileBytes(path));
  auto photo = hair::DecodeColor(bytes);
  if (!photo.ok()) return photo.status().WithContext(path);
  return photo;
}

hair::Status WriteMaskPng(const std::string& path, const strands::Mask& mask) {
  HAIR_ASSIGN_OR_RETURN(auto png, hair::EncodeGrayPng(mask.width, mask.height, mask.data));
  return hair::WriteFileAtomic(path, png);
}

hair::Status WriteColorPng(const std::string& path, const hair::ColorImage& image) {
  HAIR_ASSIGN_OR_RETURN(auto png, hair::EncodeColorPng(image));
  return hair::WriteFileAtomic(path, png);
}

struct SegmentArgs {
  std::string image, box, method = "default", out, overlay, cascade = hair::pipeline::kDefaultFaceCascade;
  int overlay_width_px = 1600;
};

int Segment(const SegmentArgs& a) {
  auto photo = ReadPhoto(a.image);
  if (!photo.ok()) return Fail(photo.status());
  strands::PixelBox box;
  json head{{"source", "--box"}};
  if (!a.box.empty()) {
    auto b = ParseBox(a.box);
    if (!b.ok()) return Fail(b.status());
    box = *b;
  } else {
    auto xml = hair::pipeline::ReadFaceCascade(a.cascade);
    if (!xml.ok()) return Fail(xml.status());
    auto found = strands::FindHeadBox(strands::HeadBoxOptions{}, *photo, *xml);
    if (!found.ok()) return Fail(found.status());
    box = found->box;
    head = json{{"source", found->face_found ? "face" : "fallback"},
                {"face_found", found->face_found},
                {"face_doubtful", found->face_doubtful},
                {"message", found->message}};
    if (found->face_found) head["face"] = BoxJson(found->face);
    spdlog::info("head box: {}", found->message);
  }
  auto r = a.method == "thesis" ? strands::SegmentHairThesis(strands::ThesisSegmentationOptions{}, *photo, box)
                                : strands::SegmentHair(strands::SegmentationOptions{}, *photo, strands::SegmentationPriors{box, {}});
  if (!r.ok()) return Fail(r.status());
  const auto& s = r->summary;
  if (auto st = WriteMaskPng(a.out, r->mask); !st.ok()) return Fail(st);
  if (!a.overlay.empty()) {
    auto img = hair::DrawMaskOverlay(*photo, r->mask, a.overlay_width_px);
    if (!img.ok()) return Fail(img.status());
    if (auto st = WriteColorPng(a.overlay, *img); !st.ok()) return Fail(st);
  }
  const double share = double(s.hair_pixels) / (double(photo->width) * photo->height);
  json j{{"ok", s.termination != hair::Termination::kFailed},
         {"image", a.image},
         {"width", photo->width},
         {"height", photo->height},
         {"method", s.method},
         {"head", head},
         {"box", BoxJson(s.box)},
         {"hair_pixels", s.hair_pixels},
         {"hair_share", share},
         {"work_scale", s.work_scale},
         {"texture_seeds", s.texture_seeds},
         {"guided_radius_px", s.guided_radius_px},
         {"termination", hair::TerminationName(s.termination)},
         {"message", s.message},
         {"time_s", s.time_s},
         {"out", a.out}};
  if (!a.overlay.empty()) j["overlay"] = a.overlay;
  std::ostringstream text;
  text << s.method << " segmentation of " << a.image << " in the box (" << s.box.x << ", " << s.box.y << ") " << s.box.width << "x" << s.box.height
       << ": " << s.hair_pixels << " hair pixels (" << int(share * 1000 + 0.5) / 10.0 << "% of the photo); " << s.BriefReport() << "\n"
       << "wrote " << a.out << (a.overlay.empty() ? "" : " and " + a.overlay);
  hair::tools::PrintResult(g_json, j, text.str());
  return s.termination == hair::Termination::kFailed ? 2 : 0;
}

struct TraceArgs {
  std::string image, mask, out, overlay, scalp, cascade = hair::pipeline::kDefaultFaceCascade;
  bool whole_image = false;
  int station = 1;
  int overlay_width_px = 1600;
  strands::OrientationOptions orientation;
  strands::TraceOptions trace;
};

hair::Result<strands::Mask> ReadMaskPng(const std::string& path, const hair::ColorImage& photo) {
  HAIR_ASSIGN_OR_RETURN(auto bytes, hair::ReadFileBytes(path));
  strands::Mask m;
  auto data = hair::DecodeGray(bytes, &m.width, &m.height);
  if (!data.ok()) return data.status().WithContext(path);
  m.data = std::move(data).value();
  if (m.width != photo.width || m.height != photo.height)
    return hair::InvalidArgument("--mask " + path + " is " + std::to_string(m.width) + "x" + std::to_string(m.height) + ", the photo " +
                                 std::to_string(photo.width) + "x" + std::to_string(photo.height));
  return m;
}

// The hair region when no --mask is given: the default segmentation in the box of a face
// detection; where that finds no hair, the whole photo. `source` says which.
strands::Mask AutomaticMask(const TraceArgs& a, const hair::ColorImage& photo, std::string* source) {
  auto xml = hair::pipeline::ReadFaceCascade(a.cascade);
  if (xml.ok()) {
    auto box = strands::FindHeadBox(strands::HeadBoxOptions{}, photo, *xml);
    if (box.ok()) {
      auto seg = strands::SegmentHair(strands::SegmentationOptions{}, photo, strands::SegmentationPriors{box->box, {}});
      if (seg.ok() && seg->summary.termination != hair::Termination::kFailed && seg->summary.hair_pixels > 0) {
        *source = "segmented (hair-strands segment's default, head box: " + box->message + ")";
        return seg->mask;
      }
    }
  }
  *source = "whole image (the automatic segmentation found no hair)";
  return strands::Mask(photo.width, photo.height, 255);
}

int Trace(const TraceArgs& a) {
  auto photo = ReadPhoto(a.image);
  if (!photo.ok()) return Fail(photo.status());
  strands::Mask mask;
  std::string mask_source;
  if (!a.mask.empty()) {
    auto m = ReadMaskPng(a.mask, *photo);
    if (!m.ok()) return Fail(m.status());
    mask = std::move(m).value();
    mask_source = "--mask " + a.mask;
  } else if (a.whole_image) {
    mask = strands::Mask(photo->width, photo->height, 255);
    mask_source = "whole image (--whole-image)";
  } else {
    mask = AutomaticMask(a, *photo, &mask_source);
  }
  strands::TraceHints hints;
  if (!a.scalp.empty()) {
    std::string text = a.scalp;
    std::replace(text.begin(), text.end(), ',', ' ');
    std::istringstream in(text);
    double x = 0, y = 0;
    if (!(in >> x >> y) || !(in >> std::ws).eof()) return Fail(hair::InvalidArgument("--scalp '" + a.scalp + "': expected X,Y in photo pixels"));
    hints.scalp_centre_px = Eigen::Vector2d(x, y);
  }
  auto field = strands::ComputeOrientationField(a.orientation, *photo, mask);
  if (!field.ok()) return Fail(field.status());
  auto traced = strands::TraceStrands(a.trace, field->field, mask, hints);
  if (!traced.ok()) return Fail(traced.status());

  hair::StrandAnnotations file;
  hair::AnnotationView view;
  view.station = a.station;
  view.image = std::filesystem::path(a.image).filename().string();
  view.width = photo->width;
  view.height = photo->height;
  int id = 0;
  for (const auto& st : traced->strands) {
    hair::AnnotatedStrand as;
    as.id = ++id;
    for (const auto& p : st.points) as.points_px.push_back({p.x(), p.y()});
    view.strands.push_back(std::move(as));
  }
  file.views.push_back(std::move(view));
  if (auto st = hair::WriteStrandAnnotations(a.out, file); !st.ok()) return Fail(st);
  if (!a.overlay.empty()) {
    auto img = hair::DrawStrandsOverlay(*photo, traced->strands, a.overlay_width_px);
    if (!img.ok()) return Fail(img.status());
    if (auto st = WriteColorPng(a.overlay, *img); !st.ok()) return Fail(st);
  }
  const auto& fs = field->summary;
  const auto& ts = traced->summary;
  json j{{"ok", ts.termination != hair::Termination::kFailed},
         {"image", a.image},
         {"width", photo->width},
         {"height", photo->height},
         {"mask", mask_source},
         {"orientation",
          {{"scale", field->scale},
           {"working_width_px", fs.working_width_px},
           {"working_height_px", fs.working_height_px},
           {"filtered_box", BoxJson(fs.filtered_box)},
           {"passes", fs.passes},
           {"mean_mask_confidence", fs.mean_mask_confidence},
           {"time_s", fs.time_s}}},
         {"trace",
          {{"seeds", ts.seeds},
           {"seeds_traced", ts.seeds_traced},
           {"strands", ts.strands},
           {"dropped_short", ts.dropped_short},
           {"mean_length_px", ts.mean_length_px},
           {"points", ts.points},
           {"occlusions_crossed", ts.occlusions_crossed},
           {"stops",
            {{"bend", ts.stopped_bend}, {"mask", ts.stopped_mask}, {"covered", ts.stopped_covered}, {"low_confidence", ts.stopped_low_confidence}}},
           {"termination", hair::TerminationName(ts.termination)},
           {"message", ts.message},
           {"time_s", ts.time_s}}},
         {"time_s", fs.time_s + ts.time_s},
         {"out", a.out}};
  if (hints.scalp_centre_px) j["scalp_px"] = {hints.scalp_centre_px->x(), hints.scalp_centre_px->y()};
  if (!a.overlay.empty()) j["overlay"] = a.overlay;
  std::ostringstream text;
  text << "mask: " << mask_source << "\n"
       << "orientation field at scale " << field->scale << " over " << fs.filtered_box.width << "x" << fs.filtered_box.height << " px, "
       << fs.BriefReport() << "\n"
       << ts.strands << " strands (mean " << int(ts.mean_length_px + 0.5) << " px, " << ts.points << " points) from " << ts.seeds_traced << " of "
       << ts.seeds << " seeds, " << ts.dropped_short << " too short; " << ts.BriefReport() << "\n"
       << "wrote " << a.out << (a.overlay.empty() ? "" : " and " + a.overlay);
  hair::tools::PrintResult(g_json, j, text.str());
  return ts.termination == hair::Termination::kFailed ? 2 : 0;
}

struct RunArgs {
  std::string session, calibration, fused, out, annotations, segmentation = "default", root_path = "flow";
  int threads = 2;
  hair::strands::RootOptions roots;
  double root_max_extension_mm = hair::strands::RootOptions().max_extension_m * 1e3;
  double root_flow_radius_mm = hair::strands::RootOptions().flow_radius_m * 1e3;
  bool keep_unreachable_roots = false;
};

int Run(const RunArgs& a) {
  hair::pipeline::StrandSessionOptions o;
  auto method = hair::pipeline::ParseSegmentationMethod(a.segmentation);
  if (!method.ok()) return Fail(method.status());
  o.segmentation = *method;
  o.annotations = a.annotations;
  o.threads = a.threads;
  o.roots = a.roots;
  o.roots.path = a.root_path == "curve" ? hair::strands::RootPath::kCurve : hair::strands::RootPath::kFlow;
  o.roots.max_extension_m = a.root_max_extension_mm * 1e-3;
  o.roots.flow_radius_m = a.root_flow_radius_mm * 1e-3;
  o.roots.drop_unreachable = !a.keep_unreachable_roots;
  auto r = hair::pipeline::RunStrandSession(o, a.session, a.calibration, a.fused, a.out);
  if (!r.ok()) return Fail(r.status());
  const auto& s = r->summary;
  std::ostringstream text;
  text << "strands of " << a.session << " (" << hair::pipeline::SegmentationMethodName(o.segmentation) << " segmentation, "
       << (a.annotations.empty() ? "automatic" : "manual") << " 2D strands)\n";
  text << "Table 3 (per view: hair pixels, hair points, cloud points) | Table 4 (2D strands/points -> 3D strands/points, fallback points)"
          " | Table 5 (strands before -> after connection)\n";
  for (const auto& v : s.views) {
    text << "  station " << v.station_id << ": " << v.hair_pixels << " px, " << v.hair_points << " of " << v.cloud_points << " points | "
         << v.strands_2d << "/" << v.points_2d << " -> " << v.strands_3d << "/" << v.points_3d << ", " << v.fallback_points << " fallback | "
         << v.strands_before_connection << " -> " << v.strands_after_connection << "\n";
    text << "    Table 6 (cloud 1/k: points, strands, strand points):";
    for (const auto& row : v.table6) text << " 1/" << row[0] << ": " << row[1] << ", " << row[2] << ", " << row[3] << ";";
    text << "\n";
    for (const auto& n : v.notes) text << "    note: " << n << "\n";
  }
  for (const auto& k : s.skipped) text << "  skipped " << k << "\n";
  const auto& sk = r->skull;
  const auto scalp = hair::pipeline::ScalpSphere(sk);
  text << "skull: " << (sk.ellipsoid ? "robust ellipsoid" : "robust sphere") << " centre (" << scalp.centre_m.x() << ", " << scalp.centre_m.y()
       << ", " << scalp.centre_m.z() << ") m, mean radius " << scalp.radius_m << " m; robust sphere centre (" << sk.robust.centre_m.x() << ", "
       << sk.robust.centre_m.y() << ", " << sk.robust.centre_m.z() << "), radius " << sk.robust.radius_m << " m; thesis (4.1)-(4.4) centre ("
       << sk.thesis.centre_m.x() << ", " << sk.thesis.centre_m.y() << ", " << sk.thesis.centre_m.z() << "), radius " << sk.thesis.radius_m << " m\n";
  text << "merge: " << s.merge.BriefReport() << "\n";
  text << "roots: " << s.roots.BriefReport() << "\n";
  text << s.BriefReport() << "\nwrote " << a.out;
  auto summary = json::parse(hair::pipeline::StrandSummaryJson(*r, o));
  summary["ok"] = true;
  summary["out"] = a.out;
  hair::tools::PrintResult(g_json, summary, text.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-strands: hair segmentation and strands of DSLR photos (thesis ch. 4)"};
  app.require_subcommand(1);
  app.fallthrough();  // --json may come before or after the subcommand
  app.add_flag("--json", g_json, "print one JSON object");
  std::string log_level = "warn";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");

  SegmentArgs seg;
  auto* sg = app.add_subcommand("segment", "the hair mask of one photo (PNG, 255 = hair)");
  sg->add_option("--image", seg.image, "the photo, JPEG or PNG")->required()->check(CLI::ExistingFile);
  sg->add_option("--box", seg.box, "head-and-hair box X,Y,W,H in photo pixels (default: from a face detection)");
  sg->add_option("--method", seg.method, "default (GrabCut seeded by colour and oriented texture) or thesis (§4.1)")
      ->check(CLI::IsMember({"default", "thesis"}));
  sg->add_option("--out", seg.out, "where to write the mask PNG")->required();
  sg->add_option("--overlay", seg.overlay, "where to write the photo with the mask drawn on it (PNG)");
  sg->add_option("--overlay-width", seg.overlay_width_px, "the overlay is shrunk to at most this wide, px (0 = full size)")
      ->check(CLI::Range(0, 100000));
  sg->add_option("--face-cascade", seg.cascade, "OpenCV face cascade XML (Debian opencv-data)");

  TraceArgs tr;
  auto* tc = app.add_subcommand("trace", "automatic 2D strands of one photo: orientation field and tracing (strands2d.json, annotation format v1)");
  tc->add_option("--image", tr.image, "the photo, JPEG or PNG")->required()->check(CLI::ExistingFile);
  tc->add_option("--mask", tr.mask, "the hair mask PNG (non-zero = hair, the photo's size); default: hair-strands segment's default mask");
  tc->add_flag("--whole-image", tr.whole_image, "without --mask, trace over the whole photo instead of segmenting it");
  tc->add_option("--out", tr.out, "where to write the strands (JSON, the strand annotation format)")->required();
  tc->add_option("--overlay", tr.overlay, "where to write the photo with the strands drawn on it (PNG)");
  tc->add_option("--overlay-width", tr.overlay_width_px, "the overlay is shrunk to at most this wide, px (0 = full size)")
      ->check(CLI::Range(0, 100000));
  tc->add_option("--scalp", tr.scalp, "X,Y: the scalp's centre in the photo, px; roots are the strand ends nearer it (default: the top of the mask)");
  tc->add_option("--station", tr.station, "the station id written in the file")->check(CLI::Range(1, 1000));
  tc->add_option("--face-cascade", tr.cascade, "OpenCV face cascade XML, for the automatic mask");
  tc->add_option("--working-width", tr.orientation.working_width_px, "width of the level the orientation field is computed on, px")
      ->check(CLI::Range(16, 100000));
  tc->add_option("--orientations", tr.orientation.num_orientations, "filters in the bank")->check(CLI::Range(16, 180));
  tc->add_option("--refinement-passes", tr.orientation.refinement_passes, "passes that re-filter the orientation field")->check(CLI::Range(0, 5));
  tc->add_option("--min-length", tr.trace.min_length_px, "strands shorter than this are dropped, px")->check(CLI::Range(0.0, 1e5));
  tc->add_option("--max-strands", tr.trace.max_strands, "at most this many strands")->check(CLI::Range(1, 1000000));

  RunArgs run;
  auto* rn = app.add_subcommand("run", "stages 1-8 on a fused session: masks, skull, 2D and 3D strands, strands.json and strands.hair");
  rn->add_option("--session", run.session, "the hair session folder")->required()->check(CLI::ExistingDirectory);
  rn->add_option("--calibration", run.calibration, "the rig calibration (hair-calibrate rig, or hair-fuse's rig-fused.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  rn->add_option("--fused", run.fused, "hair-fuse's output folder (fused.ply, station-<n>.ply)")->required()->check(CLI::ExistingDirectory);
  rn->add_option("--out", run.out, "the reconstruction folder to write")->required();
  rn->add_option("--annotations", run.annotations, "the operator's strand annotation file (v1): manual 2D strands instead of automatic")
      ->check(CLI::ExistingFile);
  rn->add_option("--segmentation", run.segmentation, "default (rig-seeded GrabCut) or thesis (§4.1)")->check(CLI::IsMember({"default", "thesis"}));
  rn->add_option("--threads", run.threads, "views processed at once")->check(CLI::Range(1, 16));
  rn->add_option("--root-max-extension-mm", run.root_max_extension_mm,
                 "a root's extension onto the scalp is at most this long, mm; farther is unreachable")
      ->check(CLI::Range(1.0, 1000.0));
  rn->add_option("--root-path", run.root_path,
                 "how a hidden root part is extended to the scalp: flow (along the hair around it, the default) or curve (one smooth curve)")
      ->check(CLI::IsMember({"flow", "curve"}));
  rn->add_option("--root-lead", run.roots.lead, "curve: the extension meets the scalp below the point this many root heights ahead of the root")
      ->check(CLI::Range(0.0, 20.0));
  rn->add_option("--root-min-descent-deg", run.roots.min_descent_deg,
                 "flow: the extension descends toward the scalp at least this steeply, degrees from its tangent plane")
      ->check(CLI::Range(0.0, 90.0));
  rn->add_option("--root-flow-radius-mm", run.root_flow_radius_mm, "flow: the strands within this of the extension give its direction, mm")
      ->check(CLI::Range(1.0, 100.0));
  rn->add_option("--root-max-turn-deg", run.roots.max_turn_deg,
                 "a root end turned farther than this from the scalp's inward normal is unreachable, degrees")
      ->check(CLI::Range(0.0, 180.0));
  rn->add_flag("--keep-unreachable-roots", run.keep_unreachable_roots,
               "keep strands whose root cannot reach the scalp, unattached (default: dropped)");

  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-strands", log_level);
  if (*sg) return Segment(seg);
  if (*rn) return Run(run);
  if (*tc) {
    if (!tr.mask.empty() && tr.whole_image) return Fail(hair::InvalidArgument("give --mask or --whole-image, not both"));
    return Trace(tr);
  }
  return Fail(hair::InvalidArgument("no subcommand"));
}
