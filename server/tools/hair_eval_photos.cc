// hair-eval's scores of photos and masks: the realism statistics of issue 12 (per station of a
// simulated session, or of one photo) and a mask's IoU, precision and recall.
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "server/eval/mask_metrics.h"
#include "server/eval/realism.h"
#include "server/pipeline/truth_scores.h"
#include "server/tools/hair_eval.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace hair::tools::eval_cli {
namespace {

// One photo and its hair mask, each from a file (JPEG/PNG; the mask PNG/PBM, non-zero = hair).
hair::Result<hair::eval::RealismStats> MeasurePhoto(const fs::path& image_path, const fs::path& mask_path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> image_bytes, hair::ReadFileBytes(image_path));
  auto image = hair::DecodeColor(image_bytes);
  if (!image.ok()) return image.status().WithContext(image_path.string());
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> mask_bytes, hair::ReadFileBytes(mask_path));
  int w = 0, h = 0;
  auto mask = hair::DecodeGray(mask_bytes, &w, &h);
  if (!mask.ok()) return mask.status().WithContext(mask_path.string());
  if (w != image->width || h != image->height)
    return hair::InvalidArgument(mask_path.string() + " is " + std::to_string(w) + "x" + std::to_string(h) + ", its photo " + image_path.string() +
                                 " " + std::to_string(image->width) + "x" + std::to_string(image->height) + ": expected the same size");
  auto r = hair::eval::MeasureHairRealism({}, *image, *mask);
  if (!r.ok()) return r.status().WithContext(image_path.string());
  return r;
}

json RealismJson(const hair::eval::RealismStats& s) {
  return {{"median_coherence", s.median_coherence}, {"coherent_share", s.coherent_share},
          {"luminance_spread", s.luminance_spread}, {"fine_contrast", s.fine_contrast},
          {"median_lightness", s.median_lightness}, {"pixels", s.pixels},
          {"coherence_pixels", s.coherence_pixels}, {"scale", s.scale}};
}

std::string RealismRow(const std::string& name, const hair::eval::RealismStats& s) {
  char line[160];
  std::snprintf(line, sizeof line, "%-9s %9.3f %10.3f %7.2f %7.3f %8d\n", name.c_str(), s.median_coherence, s.coherent_share, s.luminance_spread,
                s.fine_contrast, s.pixels);
  return line;
}

using RealismRows = std::vector<std::pair<std::string, hair::eval::RealismStats>>;

// Each present station's DSLR photo on its true hair mask, then the median row; the style from
// truth/<session>/scene.json when `style` is empty.
hair::Status MeasureSession(const std::string& session_dir, const std::string& truth_dir, std::string* style, json* j, RealismRows* rows) {
  HAIR_ASSIGN_OR_RETURN(hair::SessionManifest manifest, hair::ReadManifest(session_dir));
  const fs::path scene = fs::path(truth_dir) / "scene.json";
  if (style->empty() && fs::exists(scene)) {
    HAIR_ASSIGN_OR_RETURN(std::string text, hair::ReadFileText(scene));
    const json sj = json::parse(text, nullptr, false);
    if (sj.is_object() && sj.contains("style") && sj["style"].is_string()) *style = sj["style"];
  }
  json stations = json::array();
  std::vector<hair::eval::RealismStats> all;
  for (const auto& st : manifest.stations) {
    if (!st.present) continue;
    const std::string sd = hair::StationFolder(st.station_id), where = "station " + std::to_string(st.station_id);
    const fs::path photo = fs::path(session_dir) / sd / "dslr.jpg", truth_mask = fs::path(truth_dir) / sd / "hair_mask_dslr.png";
    for (const fs::path& f : {photo, truth_mask})
      if (!fs::exists(f)) return hair::NotFound(where + ": no " + f.string());
    auto r = MeasurePhoto(photo, truth_mask);
    if (!r.ok()) return r.status().WithContext(where);
    rows->emplace_back(where, *r);
    all.push_back(*r);
    json row = RealismJson(*r);
    row["station"] = st.station_id;
    stations.push_back(row);
  }
  if (all.empty()) return hair::NotFound(session_dir + ": no station present in its manifest");
  rows->emplace_back("median", hair::eval::MedianRealism(all));
  (*j)["session"] = session_dir, (*j)["truth"] = truth_dir, (*j)["stations"] = stations, (*j)["median"] = RealismJson(rows->back().second);
  return hair::Status::Ok();
}

// The style's targets on the last row (the photo, or the median over stations, as the issue's
// real figures are medians) into `j` and `brief`, and each station's missed ones into its row.
// Returns the missed targets for a person, empty when all are met.
hair::Result<std::string> ReportTargets(const std::string& style, const RealismRows& rows, json* j, std::string* brief) {
  HAIR_ASSIGN_OR_RETURN(auto checks, hair::eval::CheckRealismTargets({}, style, rows.back().second));
  json targets = json::array();
  std::string failed;
  *brief += "targets for " + style + (j->contains("stations") ? " hair, on the median over stations:\n" : " hair:\n");
  for (const auto& c : checks) {
    targets.push_back({{"statistic", c.statistic}, {"requirement", c.requirement}, {"value", c.value}, {"pass", c.pass}});
    char line[160];
    std::snprintf(line, sizeof line, "  %-17s %7.3f %-16s %s\n", c.statistic.c_str(), c.value, c.requirement.c_str(), c.pass ? "pass" : "FAIL");
    *brief += line;
    std::snprintf(line, sizeof line, "%s %.3f (%s)", c.statistic.c_str(), c.value, c.requirement.c_str());
    if (!c.pass) failed += (failed.empty() ? "" : ", ") + std::string(line);
  }
  (*j)["style"] = style, (*j)["targets"] = targets, (*j)["pass"] = failed.empty();
  if (j->contains("stations"))
    for (size_t i = 0; i < (*j)["stations"].size(); ++i) {
      HAIR_ASSIGN_OR_RETURN(auto station_checks, hair::eval::CheckRealismTargets({}, style, rows[i].second));
      json missed = json::array();
      for (const auto& c : station_checks)
        if (!c.pass) missed.push_back(c.statistic);
      (*j)["stations"][i]["targets_missed"] = missed;
    }
  return failed;
}

}  // namespace

// Issue 12's realism statistics per station on the true DSLR hair mask (or of one photo), with
// the style's targets when the style is known; with `check` a missed target exits 1.
int Realism(const std::string& session_dir, const std::string& truth_dir, const std::string& image, const std::string& mask, std::string style,
            bool check) {
  RealismRows rows;
  json j{{"ok", true}, {"metric", "realism"}};
  if (!image.empty()) {
    auto r = MeasurePhoto(image, mask);
    if (!r.ok()) return Fail(r.status());
    rows.emplace_back("photo", *r);
    j["image"] = image, j["mask"] = mask;
    j.update(RealismJson(*r));
  } else if (auto st = MeasureSession(session_dir, truth_dir, &style, &j, &rows); !st.ok()) {
    return Fail(st);
  }
  std::string brief = "realism of the hair pixels" + std::string(image.empty() ? " on the true DSLR hair mask" : "") + "\n" +
                      "          coherence  share>0.5  spread    fine   pixels\n";
  for (const auto& [name, s] : rows) brief += RealismRow(name, s);
  std::string failed;
  if (!style.empty()) {
    auto f = ReportTargets(style, rows, &j, &brief);
    if (!f.ok()) return Fail(f.status());
    failed = *f;
  } else if (check) {
    return Fail(hair::InvalidArgument("--check needs the hair style: give --style, or a truth folder whose scene.json names it"));
  }
  brief.pop_back();
  Print(j, brief);
  if (check && !failed.empty()) {
    if (!g_json) std::cerr << "hair-eval: realism targets for " << style << " hair not met: " << failed << "\n";
    return 1;
  }
  return 0;
}

// IoU, precision and recall of a mask (PNG or PBM, non-zero = inside) against a true mask.
int MaskScoreCommand(const std::string& mask_path, const std::string& truth_path) {
  int mw = 0, mh = 0;
  auto s = hair::pipeline::ScoreMaskFiles(mask_path, truth_path, &mw, &mh);
  if (!s.ok()) return Fail(s.status());
  json j{{"ok", true}, {"metric", "mask"}, {"mask", mask_path}, {"truth", truth_path}, {"width", mw}, {"height", mh}};
  j.update(hair::pipeline::MaskScoreJson(*s));
  char brief[200];
  std::snprintf(brief, sizeof brief, "mask %dx%d: IoU %.4f, precision %.4f, recall %.4f (%zu mask, %zu true pixels)", mw, mh, s->iou, s->precision,
                s->recall, s->mask_pixels, s->truth_pixels);
  Print(j, brief);
  return 0;
}

}  // namespace hair::tools::eval_cli
