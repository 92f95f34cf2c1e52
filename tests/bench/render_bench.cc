// The export and render stages on one reconstruction folder (issue 14: the preview render of
// ~1500 guides x 4 stations well under 2 minutes): RunExportFiles then RunRenderSession, their
// times, the render-over-photo IoU per station and the stages' JSON.
//   render_bench --session S --calibration RIG --dir DIR [--quality preview|full] [--simulate]
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "common/core/stopwatch.h"
#include "server/pipeline/export_session.h"

int main(int argc, char** argv) {
  CLI::App app{"render_bench: the export and render stages on one reconstruction folder"};
  std::string session, calibration, dir, quality = "preview", head_mesh;
  bool simulate = false, verbose = false;
  int width = 0, samples = 0, children = -1;
  app.add_option("--session", session, "the hair session")->required()->check(CLI::ExistingDirectory);
  app.add_option("--calibration", calibration, "the rig the strand stage ran with")->required()->check(CLI::ExistingFile);
  app.add_option("--dir", dir, "the reconstruction folder (fusion's and the strand stage's outputs; written into)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--quality", quality, "preview or full");
  app.add_option("--width", width, "render width, px (0: by quality)");
  app.add_option("--samples", samples, "Cycles samples (0: by quality)");
  app.add_option("--children", children, "children per guide (-1: by quality)");
  app.add_option("--head-mesh", head_mesh, "a head mesh as the emitter");
  app.add_flag("--simulate", simulate, "hair dynamics and a head turn");
  app.add_flag("--verbose", verbose, "print every progress step");
  CLI11_PARSE(app, argc, argv);
  hair::Stopwatch sw;
  auto exported = hair::pipeline::RunExportFiles({}, dir);
  if (!exported.ok()) {
    std::fprintf(stderr, "export: %s\n", exported.status().ToString().c_str());
    return 1;
  }
  std::printf("export: %s\n", exported->summary.BriefReport().c_str());
  hair::pipeline::RenderSessionOptions o;
  auto q = hair::pipeline::ParseRenderQuality(quality);
  if (!q.ok()) {
    std::fprintf(stderr, "%s\n", q.status().ToString().c_str());
    return 2;
  }
  o.quality = *q;
  o.simulate = simulate;
  o.render_width_px = width;
  o.samples = samples;
  o.children_per_guide = children;
  o.head_mesh = head_mesh;
  sw.Restart();
  auto rendered = hair::pipeline::RunRenderSession(o, session, calibration, dir, [&](double f, const std::string& step) {
    if (verbose) std::printf("  %5.1f%% %6.1f s %s\n", 100 * f, sw.ElapsedS(), step.c_str());
    return true;
  });
  if (!rendered.ok()) {
    std::fprintf(stderr, "render: %s\n", rendered.status().ToString().c_str());
    return 1;
  }
  const auto& s = rendered->summary;
  std::printf("render: %s\n  stage %.1f s wall, Blender %.1f s; hair colour (%.0f, %.0f, %.0f)\n", s.BriefReport().c_str(), s.time_s, s.blender_s,
              s.hair_rgb[0], s.hair_rgb[1], s.hair_rgb[2]);
  for (const auto& st : s.stations)
    std::printf("  station %d: IoU %.3f precision %.3f recall %.3f (%s)\n", st.station_id, st.iou, st.precision, st.recall, st.image.c_str());
  for (const auto& n : s.notes) std::printf("  note: %s\n", n.c_str());
  return 0;
}
