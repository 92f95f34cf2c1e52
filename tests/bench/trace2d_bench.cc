// Automatic 2D strands (issue 13, stage 4b) on a simulated session with its truth: per DSLR view
// the orientation field and the tracing at full resolution, timed, and the 2D precision and recall
// of the traced points against the true visible strands projected through the true rig. The
// figures beside them are the same run with no refinement pass (the plain Gabor field), the peer
// the refinement is judged against.
//   trace2d_bench --data DIR [--stations 1,2,3,4] [--overlay-dir DIR] [--json]
#include <CLI/CLI.hpp>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/rig_calibration.h"
#include "server/calib/dslr_map.h"
#include "server/eval/strand2d_metrics.h"
#include "server/export/overlay.h"
#include "server/hair/orientation.h"
#include "server/hair/trace2d.h"

namespace fs = std::filesystem;
namespace strands = hair::strands;
using nlohmann::json;

namespace {

// The one sub-folder of `dir` (a session's name).
fs::path OnlySubdir(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) return e.path();
  return {};
}

template <typename T>
T OrDie(hair::Result<T> r, const std::string& what) {
  if (!r.ok()) {
    std::cerr << "trace2d_bench: " << what << ": " << r.status().ToString() << "\n";
    std::exit(1);
  }
  return std::move(r).value();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trace2d_bench: automatic 2D strands against the simulator's truth"};
  std::string data, overlay_dir;
  std::vector<int> stations{1, 2, 3, 4};
  bool as_json = false, peer = true;
  strands::OrientationOptions oo;
  strands::TraceOptions to;
  app.add_option("--data", data, "a simulated data folder: sessions/<name>/, truth/rig.yaml, truth/<name>/")->required();
  app.add_option("--stations", stations, "stations to measure")->delimiter(',');
  app.add_option("--overlay-dir", overlay_dir, "write station-N-strands.png (1600 px wide) here");
  app.add_option("--working-width", oo.working_width_px, "OrientationOptions::working_width_px");
  app.add_option("--wavelength", oo.gabor_wavelength_px, "OrientationOptions::gabor_wavelength_px");
  app.add_option("--sigma", oo.gabor_sigma_px, "OrientationOptions::gabor_sigma_px");
  app.add_option("--refine-orientations", oo.refine_orientations, "OrientationOptions::refine_orientations");
  app.add_option("--refine-length", oo.refine_length_px, "OrientationOptions::refine_length_px");
  app.add_option("--occlusion", to.occlusion_budget_px, "TraceOptions::occlusion_budget_px");
  app.add_option("--refine", oo.refinement_passes, "OrientationOptions::refinement_passes");
  app.add_option("--seed-confidence", to.seed_min_confidence, "TraceOptions::seed_min_confidence");
  app.add_option("--seed-spacing", to.seed_spacing_px, "TraceOptions::seed_spacing_px");
  app.add_option("--bend", to.max_bend_deg, "TraceOptions::max_bend_deg");
  app.add_option("--high", to.high_confidence, "TraceOptions::high_confidence");
  app.add_option("--low", to.low_confidence, "TraceOptions::low_confidence");
  app.add_option("--min-length", to.min_length_px, "TraceOptions::min_length_px");
  app.add_option("--border-margin", to.border_margin_px, "TraceOptions::border_margin_px");
  app.add_option("--coverage", to.coverage_radius_px, "TraceOptions::coverage_radius_px");
  app.add_flag("!--no-peer", peer, "leave out the run without refinement");
  hair::eval::Strand2dMatchOptions match;
  app.add_option("--match-px", match.max_distance_px, "Strand2dMatchOptions::max_distance_px of the main score");
  app.add_option("--match-deg", match.max_angle_deg, "Strand2dMatchOptions::max_angle_deg of the main score");
  app.add_flag("--json", as_json, "one JSON object");
  CLI11_PARSE(app, argc, argv);

  const fs::path root(data);
  const fs::path session = OnlySubdir(root / "sessions");
  const std::string name = session.filename().string();
  const fs::path truth = root / "truth" / name;
  const hair::RigCalibration rig = OrDie(hair::ReadRigCalibration(root / "truth" / "rig.yaml"), "rig.yaml");
  const std::vector<hair::Strand> true_strands = OrDie(hair::ReadHairFile(truth / "strands.hair"), "strands.hair").ToStrands();
  const json visibility = json::parse(OrDie(hair::ReadFileText(truth / "visibility.json"), "visibility.json"));

  json out{{"data", data}, {"session", name}, {"views", json::array()}};
  double total_s = 0;
  for (int id : stations) {
    const hair::StationCalibration* st = rig.Station(id);
    if (!st) return std::cerr << "no station " << id << " in the rig\n", 1;
    const std::string sd = "station-" + std::to_string(id);
    const auto jpeg = OrDie(hair::ReadFileBytes(session / sd / "dslr.jpg"), sd + "/dslr.jpg");
    const hair::ColorImage photo = OrDie(hair::DecodeColor(jpeg), sd + "/dslr.jpg");
    int mw = 0, mh = 0;
    const auto mask_png = OrDie(hair::ReadFileBytes(truth / sd / "hair_mask_dslr.png"), sd + "/hair_mask_dslr.png");
    strands::Mask mask;
    mask.data = OrDie(hair::DecodeGrayPng(mask_png, &mw, &mh), "mask");
    mask.width = mw;
    mask.height = mh;

    const hair::RigidTransform station_from_rig = st->rig_from_station.Inverse();
    auto project = [&](const Eigen::Vector3d& p_rig) { return hair::calib::ProjectToDslr(*st, station_from_rig * p_rig); };
    const auto vis = visibility.at(sd).at("strands").get<std::vector<std::string>>();
    const auto truth2d = OrDie(hair::eval::ProjectVisibleStrands(true_strands, vis, project), "projection");
    strands::TraceHints hints;
    if (auto c = project(Eigen::Vector3d::Zero())) hints.scalp_centre_px = *c;  // the rig's origin, near the head's centre

    auto run = [&](const strands::OrientationOptions& o, json* j, std::vector<strands::Strand2d>* kept) {
      const std::clock_t cpu0 = std::clock();
      const auto field = OrDie(strands::ComputeOrientationField(o, photo, mask), "orientation");
      const auto traced = OrDie(strands::TraceStrands(to, field.field, mask, hints), "trace");
      const double cpu_s = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
      std::vector<hair::eval::Polyline2d> lines;
      for (const auto& s : traced.strands) lines.push_back(s.points);
      std::vector<uint8_t> flags;
      const auto score = OrDie(hair::eval::ScoreStrands2d(match, lines, truth2d, &flags), "score");
      if (kept && !overlay_dir.empty()) {  // truth green, matched traced points blue, the others red, on the photo at full size
        cv::Mat img(photo.height, photo.width, CV_8UC3, const_cast<uint8_t*>(photo.rgb.data()));
        cv::Mat canvas = img.clone() * 0.6;
        for (const auto& l : truth2d)
          for (size_t i = 1; i < l.size(); ++i)
            cv::line(canvas, cv::Point2d(l[i - 1].x(), l[i - 1].y()), cv::Point2d(l[i].x(), l[i].y()), cv::Scalar(0, 200, 0), 1, cv::LINE_AA);
        size_t k = 0;
        for (const auto& l : lines) {
          if (l.size() < 2) continue;
          for (size_t i = 0; i < l.size(); ++i) {
            const Eigen::Vector2d t = l[std::min(i + 1, l.size() - 1)] - l[i == 0 ? 0 : i - 1];
            if (t.norm() <= 0) continue;
            const bool ok = flags[k++];
            cv::circle(canvas, cv::Point2d(l[i].x(), l[i].y()), 2, ok ? cv::Scalar(60, 60, 255) : cv::Scalar(255, 40, 40), cv::FILLED);
          }
        }
        cv::Mat m(mask.height, mask.width, CV_8U, const_cast<uint8_t*>(mask.data.data()));
        cv::Mat crop = canvas(cv::boundingRect(m)), bgr;
        cv::cvtColor(crop, bgr, cv::COLOR_RGB2BGR);
        fs::create_directories(overlay_dir);
        cv::imwrite((fs::path(overlay_dir) / (sd + "-match.png")).string(), bgr);
      }
      hair::eval::Strand2dMatchOptions tight;
      tight.max_distance_px = 2.5;
      tight.max_angle_deg = 10;
      const auto score_tight = OrDie(hair::eval::ScoreStrands2d(tight, lines, truth2d), "score");
      // Roots: the share of traced strands whose first point is nearer the projected root end of
      // the nearest true run than its last (undirected matching cannot see this).
      *j = json{{"strands", traced.summary.strands},
                {"seeds", traced.summary.seeds},
                {"dropped_short", traced.summary.dropped_short},
                {"mean_length_px", traced.summary.mean_length_px},
                {"points", score.points},
                {"precision_5px_20deg", score.precision},
                {"recall_5px_20deg", score.recall},
                {"precision_2.5px_10deg", score_tight.precision},
                {"median_distance_px", score.median_distance_px},
                {"orientation_s", field.summary.time_s},
                {"trace_s", traced.summary.time_s},
                {"time_s", field.summary.time_s + traced.summary.time_s},
                {"cpu_s", cpu_s},
                {"stops",
                 {{"bend", traced.summary.stopped_bend},
                  {"mask", traced.summary.stopped_mask},
                  {"covered", traced.summary.stopped_covered},
                  {"low_confidence", traced.summary.stopped_low_confidence}}}};
      if (kept) *kept = traced.strands;
      (*j)["mean_mask_confidence"] = field.summary.mean_mask_confidence;
      if (kept && !overlay_dir.empty()) {  // the confidence of the filtered box, 255 = 1
        const auto& b = field.summary.filtered_box;
        std::vector<uint8_t> grey(size_t(b.width) * b.height);
        for (int y = 0; y < b.height; ++y)
          for (int x = 0; x < b.width; ++x) grey[size_t(y) * b.width + x] = uint8_t(255 * field.field.conf(b.x + x, b.y + y));
        fs::create_directories(overlay_dir);
        (void)hair::WriteFileAtomic(fs::path(overlay_dir) / (sd + "-confidence.png"), OrDie(hair::EncodeGrayPng(b.width, b.height, grey), "png"));
      }
    };
    json view{{"station", id}, {"true_runs", truth2d.size()}};
    std::vector<strands::Strand2d> kept;
    json ours;
    run(oo, &ours, &kept);
    view["default"] = ours;
    total_s += ours["time_s"].get<double>();
    if (peer) {
      strands::OrientationOptions plain = oo;
      plain.refinement_passes = 0;
      json p;
      run(plain, &p, nullptr);
      view["no_refinement"] = p;
    }
    if (!overlay_dir.empty()) {
      fs::create_directories(overlay_dir);
      const auto img = OrDie(hair::DrawStrandsOverlay(photo, kept, 1600), "overlay");
      const auto png = OrDie(hair::EncodeColorPng(img), "png");
      const fs::path p = fs::path(overlay_dir) / (sd + "-strands.png");
      if (auto s = hair::WriteFileAtomic(p, png); !s.ok()) return std::cerr << s.ToString() << "\n", 1;
      view["overlay"] = p.string();
    }
    if (!as_json) {
      std::printf(
          "%s %s: %d strands, mean %.0f px, P(5px,20deg) %.3f, R %.3f, P(2.5px,10deg) %.3f, median dist %.2f px, %.2f s (field %.2f + trace %.2f; "
          "CPU %.2f s)",
          name.c_str(), sd.c_str(), ours["strands"].get<int>(), ours["mean_length_px"].get<double>(), ours["precision_5px_20deg"].get<double>(),
          ours["recall_5px_20deg"].get<double>(), ours["precision_2.5px_10deg"].get<double>(), ours["median_distance_px"].get<double>(),
          ours["time_s"].get<double>(), ours["orientation_s"].get<double>(), ours["trace_s"].get<double>(), ours["cpu_s"].get<double>());
      if (peer) {
        const json& p = view["no_refinement"];
        std::printf("  | no refinement: %d strands, P %.3f, R %.3f, %.2f s", p["strands"].get<int>(), p["precision_5px_20deg"].get<double>(),
                    p["recall_5px_20deg"].get<double>(), p["time_s"].get<double>());
      }
      std::printf("\n");
      std::fflush(stdout);
    }
    out["views"].push_back(view);
  }
  out["total_s"] = total_s;
  if (as_json)
    std::cout << out.dump(2) << "\n";
  else
    std::printf("total %.2f s for %zu views (orientation + trace, photo decoding excluded)\n", total_s, stations.size());
  return 0;
}
