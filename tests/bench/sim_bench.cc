// Benchmark: one full simulated 4-station hair session (5,000 strands, depth + RGB + 4752x3168 DSLR,
// written to the session store). Target: under 30 s. The single-thread run is the baseline beside it.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "common/sim/sim_session.h"

namespace {

void BM_FullSession(benchmark::State& state) {
  const int strands = int(state.range(0));
  const int threads = int(state.range(1));
  auto rig = hair::sim::MakeRig({});
  auto head = hair::sim::MakeHead({});
  hair::sim::HairOptions ho;
  ho.num_strands = strands;
  std::filesystem::path out = std::filesystem::temp_directory_path() / "hair-sim-bench";
  double render = 0;
  uint64_t bytes = 0;
  for (auto _ : state) {
    std::filesystem::remove_all(out);
    hair::sim::Scene scene = hair::sim::MakeStudio();
    scene.head = *head;
    scene.hair = *hair::sim::GrowHair(*head, ho);
    hair::sim::SimCaptureOptions o;
    o.out = out;
    o.threads = threads;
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

BENCHMARK(BM_FullSession)->Args({5000, 1})->Args({5000, 0})->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
