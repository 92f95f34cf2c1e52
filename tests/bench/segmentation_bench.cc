// Benchmark: 2D hair segmentation (issue 13, stage 1) on simulated sessions, the thesis's method
// beside the default, each timed per full-resolution DSLR photo and scored against the true DSLR
// hair mask. The default's prior is the fused cloud's head region projected through the rig
// calibration; the thesis's crop box is that region's bounding box (the operator's rectangle).
// Photos without a rig (--photos, e.g. ../shared/data/photos) use FindHeadBox instead.
//
//   segmentation_bench --dev DIR [--dev ...] [--calibration rig.yaml] [--overlays DIR]
//   segmentation_bench --photos ../shared/data/photos
#include <CLI/CLI.hpp>

#include <ctime>

#include <cstdio>
#include <filesystem>

#include "common/codec/image_codec.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "server/eval/mask_metrics.h"
#include "server/export/overlay.h"
#include "server/hair/segmentation.h"
#include "server/pipeline/fuse_session.h"

namespace fs = std::filesystem;
namespace strands = hair::strands;

namespace {

template <typename T>
T OrDie(hair::Result<T> r, const std::string& what) {
  if (!r.ok()) {
    std::fprintf(stderr, "segmentation_bench: %s: %s\n", what.c_str(), r.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

strands::Mask ReadMask(const fs::path& p) {
  auto bytes = OrDie(hair::ReadFileBytes(p), p.string());
  strands::Mask m;
  m.data = OrDie(hair::DecodeGray(bytes, &m.width, &m.height), p.string());
  return m;
}

hair::ColorImage ReadPhoto(const fs::path& p) { return OrDie(hair::DecodeColor(OrDie(hair::ReadFileBytes(p), p.string())), p.string()); }

hair::eval::MaskScore Score(const strands::Mask& m, const strands::Mask& t) {
  return OrDie(hair::eval::ScoreMask(m.data, m.width, m.height, t.data, t.width, t.height), "score");
}

void WriteOverlay(const fs::path& dir, const std::string& name, const hair::ColorImage& photo, const strands::Mask& m) {
  if (dir.empty()) return;
  fs::create_directories(dir);
  auto img = OrDie(hair::DrawMaskOverlay(photo, m, 1200), "overlay");
  auto png = OrDie(hair::EncodeColorPng(img), "png");
  (void)hair::WriteFileAtomic(dir / (name + ".png"), png);
}

// Where a mask is wrong: true positives grey, false positives red, false negatives blue.
void WriteErrors(const fs::path& dir, const std::string& name, const strands::Mask& m, const strands::Mask& t) {
  if (dir.empty()) return;
  hair::ColorImage img(m.width, m.height);
  for (size_t i = 0; i < m.data.size(); ++i) {
    const bool a = m.data[i] != 0, b = t.data[i] != 0;
    uint8_t* px = &img.rgb[3 * i];
    px[0] = a && b ? 160 : (a ? 255 : 0);
    px[1] = a && b ? 160 : 0;
    px[2] = a && b ? 160 : (b ? 255 : 0);
  }
  WriteOverlay(dir, name, img, strands::Mask(m.width, m.height, 0));
}

struct Totals {
  double iou_default = 0, iou_thesis = 0, time_default = 0, time_thesis = 0, min_default = 1;
  int views = 0, default_better = 0;
};

void Row(const std::string& name, const hair::eval::MaskScore& d, double td, const hair::eval::MaskScore& t, double tt, Totals* tot) {
  std::printf("%-28s default IoU %.4f P %.4f R %.4f %6.3f s | thesis IoU %.4f P %.4f R %.4f %6.3f s\n", name.c_str(), d.iou, d.precision, d.recall,
              td, t.iou, t.precision, t.recall, tt);
  tot->iou_default += d.iou, tot->iou_thesis += t.iou, tot->time_default += td, tot->time_thesis += tt, ++tot->views;
  tot->min_default = std::min(tot->min_default, d.iou);
  tot->default_better += d.iou > t.iou;
}

strands::SegmentationOptions g_options;

strands::PixelBox TruthBox(const strands::Mask& t) {
  int x0 = t.width, y0 = t.height, x1 = -1, y1 = -1;
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x)
      if (t.at(x, y)) x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  if (x1 < 0) return {};
  const int gx = (x1 - x0) / 20, gy = (y1 - y0) / 20;
  return {x0 - gx, y0 - gy, x1 - x0 + 1 + 2 * gx, y1 - y0 + 1 + 2 * gy};
}

void Dev(const fs::path& dev, const std::string& calibration, const fs::path& overlays, Totals* tot) {
  const fs::path truth = dev / "truth";
  const auto rig = OrDie(hair::ReadRigCalibration(calibration.empty() ? truth / "rig.yaml" : fs::path(calibration)), "rig");
  const auto cloud = OrDie(hair::ReadPly(dev / "fused" / "fused.ply"), "fused.ply").cloud;
  const auto head = OrDie(strands::HeadRegionPoints({}, cloud.points), "head region");
  std::printf("%s: %zu fused points, %zu in the head region\n", dev.string().c_str(), cloud.points.size(), head.size());
  for (const auto& entry : fs::directory_iterator(dev / "sessions")) {
    const std::string session = entry.path().filename().string();
    for (const auto& st : rig.stations) {
      const fs::path photo_path = entry.path() / ("station-" + std::to_string(st.station_id)) / "dslr.jpg";
      if (!fs::exists(photo_path)) continue;
      const auto photo = ReadPhoto(photo_path);
      const auto t_mask = ReadMask(truth / session / ("station-" + std::to_string(st.station_id)) / "hair_mask_dslr.png");
      hair::Stopwatch prior_clock;
      strands::SegmentationPriors priors;
      priors.head_region = strands::ProjectRegion(st, head, 12);
      const double t_prior = prior_clock.ElapsedS();
      hair::Stopwatch c1;
      const std::clock_t cpu0 = std::clock();
      auto d = OrDie(strands::SegmentHair(g_options, photo, priors), "default");
      const double td = c1.ElapsedS() + t_prior;
      std::printf("  default: %.3f s CPU (+ %.3f s wall for the prior)\n", double(std::clock() - cpu0) / CLOCKS_PER_SEC, t_prior);
      hair::Stopwatch c2;
      const std::clock_t cpu1 = std::clock();
      auto t = OrDie(strands::SegmentHairThesis({}, photo, d.summary.box), "thesis");
      const double tt = c2.ElapsedS();
      std::printf("  thesis: %.3f s CPU\n", double(std::clock() - cpu1) / CLOCKS_PER_SEC);
      // The thesis's operator rectangle: the true hair's bounding box, grown by 5%.
      if (const strands::PixelBox tb = TruthBox(t_mask); !tb.empty()) {
        const auto sc = Score(OrDie(strands::SegmentHairThesis({}, photo, tb), "thesis, operator box").mask, t_mask);
        std::printf("  thesis in the operator's box (true hair's box + 5%%): IoU %.4f P %.4f R %.4f\n", sc.iou, sc.precision, sc.recall);
      }
      const std::string name = dev.filename().string() + "/station-" + std::to_string(st.station_id);
      const auto cover = Score(priors.head_region, t_mask);
      std::printf("  head region: recall of the true hair %.4f, precision %.4f\n", cover.recall, cover.precision);
      Row(name, Score(d.mask, t_mask), td, Score(t.mask, t_mask), tt, tot);
      WriteOverlay(overlays, dev.filename().string() + "-s" + std::to_string(st.station_id) + "-default", photo, d.mask);
      WriteOverlay(overlays, dev.filename().string() + "-s" + std::to_string(st.station_id) + "-thesis", photo, t.mask);
      WriteErrors(overlays, dev.filename().string() + "-s" + std::to_string(st.station_id) + "-errors", d.mask, t_mask);
    }
  }
}

void Photos(const fs::path& dir, const fs::path& overlays, Totals* tot) {
  const auto xml = OrDie(hair::pipeline::ReadFaceCascade(hair::pipeline::kDefaultFaceCascade), "cascade");
  std::vector<fs::path> photos;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".jpg") photos.push_back(e.path());
  std::sort(photos.begin(), photos.end());
  for (const auto& p : photos) {
    const fs::path mask_path = p.parent_path() / (p.stem().string() + "-mask.pbm");
    if (!fs::exists(mask_path)) continue;
    const auto photo = ReadPhoto(p);
    const auto t_mask = ReadMask(mask_path);
    hair::Stopwatch c1;
    const auto box = OrDie(strands::FindHeadBox({}, photo, xml), "head box");
    auto d = OrDie(strands::SegmentHair(g_options, photo, {box.box, {}}), "default");
    const double td = c1.ElapsedS();
    hair::Stopwatch c2;
    auto t = OrDie(strands::SegmentHairThesis({}, photo, box.box), "thesis");
    const double tt = c2.ElapsedS();
    std::printf("  %s: %s\n", p.stem().string().c_str(), box.message.c_str());
    Row(p.stem().string(), Score(d.mask, t_mask), td, Score(t.mask, t_mask), tt, tot);
    WriteOverlay(overlays, p.stem().string() + "-default", photo, d.mask);
    WriteOverlay(overlays, p.stem().string() + "-thesis", photo, t.mask);
    WriteErrors(overlays, p.stem().string() + "-errors", d.mask, t_mask);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"segmentation_bench: the thesis's hair segmentation beside the default, IoU and time per photo"};
  std::vector<std::string> devs;
  std::string calibration, photos, overlays;
  app.add_option("--dev", devs, "simulated folders holding sessions/, truth/ and fused/ (hair-sim + hair-fuse)");
  app.add_option("--calibration", calibration, "rig calibration to project the head region through (default: truth/rig.yaml)");
  app.add_option("--photos", photos, "a folder of photos NAME.jpg with true masks NAME-mask.pbm");
  app.add_option("--overlays", overlays, "write each mask's overlay PNG here");
  auto& o = g_options;
  app.add_option("--work-width", o.work_width_px, "default: working width, px");
  app.add_option("--refine-scale", o.refine_scale, "default: refinement scale (0 = none)");
  app.add_option("--band", o.band_px, "default: refinement band, working px");
  app.add_option("--prior-weight", o.prior_weight, "default: refinement prior weight");
  app.add_option("--iterations", o.grabcut_iterations, "default: GrabCut iterations");
  app.add_option("--open", o.open_px, "default: opening radius");
  app.add_option("--min-part", o.min_part_fraction, "default: smallest part kept");
  app.add_option("--min-coherence", o.min_coherence, "default: coherence of a hair seed");
  app.add_option("--texture-seed-share", o.texture_seed_share, "default: textured pixels seed hair where fewer than this share are oriented");
  app.add_option("--texture-seed-energy", o.texture_seed_energy, "default: gradient energy of a textured pixel");
  CLI11_PARSE(app, argc, argv);
  Totals tot;
  for (const auto& d : devs) Dev(d, calibration, overlays, &tot);
  if (!photos.empty()) Photos(photos, overlays, &tot);
  if (tot.views == 0) return 1;
  std::printf("%d views: default mean IoU %.4f (min %.4f), %.3f s per photo; thesis mean IoU %.4f, %.3f s per photo; default better on %d\n",
              tot.views, tot.iou_default / tot.views, tot.min_default, tot.time_default / tot.views, tot.iou_thesis / tot.views,
              tot.time_thesis / tot.views, tot.default_better);
  return 0;
}
