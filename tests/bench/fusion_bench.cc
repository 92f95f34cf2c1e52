// The fusion stage's time on one session, four stations of about 300k depth readings each: with
// the ICP refinement, and beside it the same stage without it (the calibration alone).
//   fusion_bench --session DIR/sessions/<s> --calibration DIR/truth/rig.yaml [--repeat 5]
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "common/core/stopwatch.h"
#include "common/io/rig_calibration.h"
#include "server/fusion/fuse.h"
#include "server/pipeline/fuse_session.h"

int main(int argc, char** argv) {
  CLI::App app{"fusion_bench: the fusion stage's time, refined and calibration-only, on one session"};
  std::string session, calibration;
  int repeat = 5, threads = 2;
  app.add_option("--session", session, "a hair session folder")->required()->check(CLI::ExistingDirectory);
  app.add_option("--calibration", calibration, "its rig calibration")->required()->check(CLI::ExistingFile);
  app.add_option("--repeat", repeat, "runs per variant; the median is reported")->check(CLI::Range(1, 100));
  app.add_option("--threads", threads, "threads of the stage")->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);
  auto rig = hair::ReadRigCalibration(calibration);
  if (!rig.ok()) return std::fprintf(stderr, "fusion_bench: %s\n", rig.status().ToString().c_str()), 1;
  const hair::Stopwatch load;
  auto inputs = hair::pipeline::LoadFusionInputs(session, threads);
  if (!inputs.ok()) return std::fprintf(stderr, "fusion_bench: %s\n", inputs.status().ToString().c_str()), 1;
  const double load_s = load.ElapsedS();
  std::printf("# %s: %zu stations, loaded in %.3f s; %d threads\n", session.c_str(), inputs->stations.size(), load_s, threads);
  std::printf("%-34s %10s %10s %10s %12s\n", "variant", "median s", "min s", "max s", "fused points");
  for (bool refine : {false, true}) {
    hair::fusion::FusionOptions o;
    o.refine = refine;
    o.threads = threads;
    std::vector<double> t;
    size_t points = 0;
    for (int k = 0; k < repeat; ++k) {
      auto r = hair::fusion::FuseStations(o, *rig, inputs->stations);
      if (!r.ok()) return std::fprintf(stderr, "fusion_bench: %s\n", r.status().ToString().c_str()), 1;
      t.push_back(r->summary.time_s);
      points = r->fused.size();
    }
    std::sort(t.begin(), t.end());
    std::printf("%-34s %10.3f %10.3f %10.3f %12zu\n", refine ? "stage with ICP + pose graph" : "stage, calibration only (baseline)", t[t.size() / 2],
                t.front(), t.back(), points);
  }
  return 0;
}
