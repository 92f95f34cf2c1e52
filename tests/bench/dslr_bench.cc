// Benchmark: developing one 4752x3168 DSLR view of a hairy head. DevelopDslr (lens blur by depth,
// ISO noise, white balance) beside DevelopColor, the plain develop the DSLR used before it, in the
// same run. Target: DevelopDslr at most ~1 s more per station than the baseline.
#include <benchmark/benchmark.h>

#include <random>

#include "common/sim/hair_growth.h"
#include "common/sim/head.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"

namespace {

const hair::sim::Frame& View() {
  static const hair::sim::Frame view = [] {
    auto rig = hair::sim::MakeRig({});
    auto head = hair::sim::MakeHead({});
    hair::sim::Scene scene = hair::sim::MakeStudio();
    scene.head = *head;
    scene.hair = *hair::sim::GrowHair(*head, {});
    return hair::sim::RenderDslrView(scene, rig->truth.stations[2]);
  }();
  return view;
}

void BM_DevelopColorBaseline(benchmark::State& state) {
  const hair::sim::Frame& view = View();
  std::mt19937_64 rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(hair::sim::DevelopColor(view, {1.0, 1.6}, rng));
}

void BM_DevelopDslr(benchmark::State& state) {
  const hair::sim::Frame& view = View();
  hair::sim::DslrSensorOptions o;
  o.f_number = double(state.range(0));
  std::mt19937_64 rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(hair::sim::DevelopDslr(view, o, rng));
}

}  // namespace

BENCHMARK(BM_DevelopColorBaseline)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DevelopDslr)->Arg(8)->Arg(4)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
