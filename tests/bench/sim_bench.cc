// Benchmark: one full simulated 4-station hair session (depth + RGB + 4752x3168 DSLR, written to the
// session store). Target (issue 12, item 6): 30,000 strands with the Marschner renderer and its shadow
// maps in under 30 s on two cores. Beside it in the same run, the baseline: today's renderer
// (Kajiya-Kay, no shadows) on the same scene, and the 5,000-strand single-thread run.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "common/sim/sim_session.h"

namespace {

void BM_FullSession(benchmark::State& state) {
  const int strands = int(state.range(0));
  const int threads = int(state.range(1));
  const auto shading = state.range(2) ? hair::sim::HairShading::kMarschner : hair::sim::HairShading::kKajiyaKay;
  state.SetLabel(state.range(2) ? "marschner+shadows" : "kajiya-kay (baseline)");
  auto rig = hair::sim::MakeRig({});
  auto head = hair::sim::MakeHead({});
  hair::sim::HairOptions ho;
  ho.num_strands = strands;
  auto hair = hair::sim::GrowHair(*head, ho);
  std::filesystem::path out = std::filesystem::temp_directory_path() / "hair-sim-bench";
  double render = 0;
  uint64_t bytes = 0;
  for (auto _ : state) {
    std::filesystem::remove_all(out);
    // A new scene each time, so the shadow maps are built inside the timed session.
    hair::sim::Scene scene = hair::sim::MakeStudio();
    scene.head = *head;
    scene.hair = *hair;
    hair::sim::SimCaptureOptions o;
    o.out = out;
    o.threads = threads;
    o.render.hair_shading = shading;
    auto r = hair::sim::WriteSimCapture(*rig, scene, o);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      break;
    }
    for (double s : r->station_seconds) render += s;
    bytes = r->bytes;
  }
  std::filesystem::remove_all(out);
  state.counters["station_render_s"] = render / 4 / double(state.iterations());
  state.counters["session_MB"] = bytes / 1e6;
}

// Args: strands, threads (0 = one per core), shading (0 = Kajiya-Kay baseline, 1 = Marschner).
BENCHMARK(BM_FullSession)
    ->Args({30000, 0, 0})
    ->Args({30000, 0, 1})
    ->Args({5000, 1, 0})
    ->Args({5000, 1, 1})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
