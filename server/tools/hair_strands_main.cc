// hair-strands: the strand pipeline's stages (thesis ch. 4) on a session or a single photo.
//   hair-strands segment --image PHOTO [--box X,Y,W,H] [--method thesis|default] --out MASK.png
//                [--overlay OUT.png] [--face-cascade FILE] [--json]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/codec/image_codec.h"
#include "common/core/logging.h"
#include "common/io/file_util.h"
#include "server/export/overlay.h"
#include "server/hair/segmentation.h"
#include "server/pipeline/fuse_session.h"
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
    head = json{{"source", found->face_found ? "face" : "fallback"}, {"face_found", found->face_found}, {"message", found->message}};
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

  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-strands", log_level);
  if (*sg) return Segment(seg);
  return Fail(hair::InvalidArgument("no subcommand"));
}
