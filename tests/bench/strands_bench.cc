// The strand stage's time on one fused session (issue 13: 4 views at full DSLR resolution in
// <= 10 s): hair-strands run's whole stage with the default segmentation, and beside it the same
// stage with the thesis's segmentation (§4.1); wall and CPU time, with and without the Table 6
// re-lifts (the thinned clouds are a report, not part of making strands).
//   strands_bench --session S --calibration F/rig-fused.yaml --fused F [--repeat 3] [--threads 2]
#include <CLI/CLI.hpp>
#include <ctime>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "common/core/stopwatch.h"
#include "server/pipeline/strand_session.h"

namespace {

double CpuS() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"strands_bench: the strand stage's time on one fused session, default and thesis segmentation"};
  std::string session, calibration, fused, out = "/tmp/strands_bench_out";
  int repeat = 3, threads = 2;
  app.add_option("--session", session, "a hair session folder")->required()->check(CLI::ExistingDirectory);
  app.add_option("--calibration", calibration, "the rig the fused cloud is in (hair-fuse's rig-fused.yaml)")->required()->check(CLI::ExistingFile);
  app.add_option("--fused", fused, "hair-fuse's output folder")->required()->check(CLI::ExistingDirectory);
  app.add_option("--out", out, "where the runs write (overwritten)");
  app.add_option("--repeat", repeat, "runs per variant; the median is reported")->check(CLI::Range(1, 100));
  app.add_option("--threads", threads, "views at once")->check(CLI::Range(1, 16));
  CLI11_PARSE(app, argc, argv);
  std::printf("# %s, %d threads; times are medians of %d runs, including reading the photos and writing every output\n", session.c_str(), threads,
              repeat);
  std::printf("%-44s %9s %9s %9s %9s %9s %8s\n", "variant", "wall s", "CPU s", "segment", "orient", "trace", "strands");
  struct Variant {
    const char* name;
    hair::pipeline::SegmentationMethod seg;
    bool table6;
  };
  for (const Variant& v : {Variant{"default segmentation", hair::pipeline::SegmentationMethod::kDefault, false},
                           Variant{"thesis segmentation (§4.1)", hair::pipeline::SegmentationMethod::kThesis, false},
                           Variant{"default segmentation, with Table 6 re-lifts", hair::pipeline::SegmentationMethod::kDefault, true}}) {
    hair::pipeline::StrandSessionOptions o;
    o.segmentation = v.seg;
    o.threads = threads;
    if (!v.table6) o.table6_keep_one_in.clear();
    std::vector<double> wall, cpu, seg, orient, trace;
    size_t strands = 0;
    for (int k = 0; k < repeat; ++k) {
      const hair::Stopwatch sw;
      const double c0 = CpuS();
      auto r = hair::pipeline::RunStrandSession(o, session, calibration, fused, out);
      if (!r.ok()) return std::fprintf(stderr, "strands_bench: %s\n", r.status().ToString().c_str()), 1;
      wall.push_back(sw.ElapsedS());
      cpu.push_back(CpuS() - c0);
      double s = 0, f = 0, t = 0;
      for (const auto& view : r->summary.views) {
        s += view.segment_s;
        f += view.orientation_s;
        t += view.trace_s;
      }
      seg.push_back(s);
      orient.push_back(f);
      trace.push_back(t);
      strands = r->summary.final_strands;
    }
    auto median = [](std::vector<double> x) {
      std::sort(x.begin(), x.end());
      return x[x.size() / 2];
    };
    std::printf("%-44s %9.2f %9.2f %9.2f %9.2f %9.2f %8zu\n", v.name, median(wall), median(cpu), median(seg), median(orient), median(trace), strands);
  }
  std::printf("# segment/orient/trace: wall seconds summed over the views (views run %d at a time)\n", threads);
  return 0;
}
