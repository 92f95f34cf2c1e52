// How finely the session must store the temporally filtered depth (DESIGN §5, §3.2.2). The filter
// averages N Kinect frames, so its mean carries fractions of a millimetre. This test measures, on a
// simulated station at the rig's working distance, how much each storage unit adds to the error of
// that mean against the true depth. The session's unit (StationRenderOptions::depth_unit_m and the
// node's capture) follows from these figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/geometry/depth.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"

namespace hair::sim {
namespace {

struct Errors {
  double mean_rms_mm = 0, stored_rms_mm = 0;
  size_t pixels = 0;
};

// RMS against the truth of the float mean and of the mean stored in unit_m counts, over the
// pixels where every frame had a reading of the head (nearer than 1.5 m) and not of hair.
Errors Measure(const StationViews& views, const TemporalFilterResult& f, int frames, double unit_m) {
  DepthImage q = QuantizeDepth(f, unit_m);
  Errors e;
  double s_mean = 0, s_q = 0;
  for (size_t i = 0; i < f.mean_m.size(); ++i) {
    if (f.count[i] != frames || views.depth.hair[i] || views.depth.z_m[i] <= 0 || views.depth.z_m[i] > 1.5) continue;
    double t = views.depth.z_m[i];
    s_mean += std::pow(f.mean_m[i] - t, 2);
    s_q += std::pow(q.data[i] * unit_m - t, 2);
    ++e.pixels;
  }
  e.mean_rms_mm = 1e3 * std::sqrt(s_mean / double(e.pixels));
  e.stored_rms_mm = 1e3 * std::sqrt(s_q / double(e.pixels));
  return e;
}

TEST(DepthStorage, QuarterMillimetreKeepsTheFilteredMeanAndMillimetresDoNot) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  Scene scene = MakeStudio();
  auto head = MakeHead({});
  ASSERT_TRUE(head.ok());
  scene.head = *head;
  StationViews views = RenderStationViews(scene, rig->truth.stations[0]);
  StationRenderOptions o;
  o.depth_unit_m = 1e-3;  // each Kinect frame arrives in OpenNI's whole millimetres
  std::mt19937_64 rng(7);
  std::vector<DepthImage> frames;
  for (int k = 0; k < o.depth_frames; ++k) frames.push_back(NextDepthFrame(views, o, rng));
  TemporalFilterResult f = TemporalFilter(frames);
  Errors mm = Measure(views, f, o.depth_frames, 1e-3);
  Errors quarter = Measure(views, f, o.depth_frames, 0.25e-3);
  std::printf("depth storage over %zu head pixels, %d frames: mean %.3f mm RMS; stored in 1 mm %.3f mm, in 0.25 mm %.3f mm\n", mm.pixels,
              o.depth_frames, mm.mean_rms_mm, mm.stored_rms_mm, quarter.stored_rms_mm);
  ASSERT_GT(mm.pixels, 5000u);
  // What the storage adds, in quadrature. Whole millimetres round by up to 0.5 mm (0.29 mm RMS)
  // an average that is itself good to under a millimetre; quarter millimetres add 0.07 mm RMS.
  auto added = [](const Errors& e) { return std::sqrt(std::max(0.0, e.stored_rms_mm * e.stored_rms_mm - e.mean_rms_mm * e.mean_rms_mm)); };
  std::printf("added by the storage: 1 mm %.3f mm RMS, 0.25 mm %.3f mm RMS\n", added(mm), added(quarter));
  EXPECT_GT(added(mm), 0.2);
  EXPECT_LT(added(quarter), 0.1);
  EXPECT_LT(quarter.stored_rms_mm, 1.01 * quarter.mean_rms_mm);
  // And 16 bits of quarter millimetres reach 16.4 m, past the Kinect's 4 m range (10 m far mode).
  EXPECT_GT(65535 * 0.25e-3, 10.0);
}

}  // namespace
}  // namespace hair::sim
