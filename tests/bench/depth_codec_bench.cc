// Benchmark: the lossless depth codec beside PNG (OpenCV, default level) and zstd level 1 on the
// raw pixels, on the three real Kinect frames and on simulated station frames. One core.
// Time per frame is the reported time divided by the frame count (3), or 1 / frames_per_s.
#include <benchmark/benchmark.h>
#include <zstd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/codec/depth_codec.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"
#include "tests/support/test_data.h"

namespace {

using hair::DepthImage;

std::vector<DepthImage> RealFrames() {
  std::vector<DepthImage> out;
  for (const char* name :
       {"frame_20121214T142255.814212_depth.tiff", "frame_20121214T142256.068683_depth.tiff", "frame_20121214T142256.332395_depth.tiff"}) {
    auto p = hair::testing::TestDataFile(std::string("kinect_frames/") + name);
    if (p.empty()) continue;
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    DepthImage d(m.cols, m.rows);
    for (int v = 0; v < m.rows; ++v)
      for (int u = 0; u < m.cols; ++u) d.at(u, v) = m.at<uint16_t>(v, u);
    out.push_back(d);
  }
  return out;
}

std::vector<DepthImage> SimFrames() {
  std::vector<DepthImage> out;
  auto rig = hair::sim::MakeRig({});
  hair::sim::Scene scene = hair::sim::MakeStudio();
  scene.head = *hair::sim::MakeHead({});
  hair::sim::HairOptions ho;
  ho.num_strands = 3000;
  scene.hair = *hair::sim::GrowHair(*scene.head, ho);
  hair::sim::StationRenderOptions o;
  o.dslr = false;
  for (int s = 0; s < 3; ++s) out.push_back(hair::sim::RenderStation(scene, rig->truth.stations[size_t(s)], o)->depth);
  return out;
}

const std::vector<DepthImage>& Frames(int set) {
  if (set == 0) {
    static const std::vector<DepthImage> real = RealFrames();
    return real;
  }
  static const std::vector<DepthImage> sim = SimFrames();
  return sim;
}

size_t RawBytes(const std::vector<DepthImage>& f) {
  size_t n = 0;
  for (const auto& d : f) n += d.data.size() * 2;
  return n;
}

std::vector<uint8_t> Png(const DepthImage& d) {
  std::vector<uint8_t> out;
  cv::imencode(".png", cv::Mat(d.height, d.width, CV_16U, const_cast<uint16_t*>(d.data.data())), out);
  return out;
}

std::vector<uint8_t> Zstd(const DepthImage& d) {
  std::vector<uint8_t> out(ZSTD_compressBound(d.data.size() * 2));
  out.resize(ZSTD_compress(out.data(), out.size(), d.data.data(), d.data.size() * 2, 1));
  return out;
}

size_t Total(const std::vector<DepthImage>& f, std::vector<uint8_t> (*enc)(const DepthImage&)) {
  size_t n = 0;
  for (const auto& d : f) n += enc(d).size();
  return n;
}

// Ratio, and the frame count as a rate so that the report shows frames per second.
void Report(benchmark::State& state, const std::vector<DepthImage>& f, size_t coded) {
  state.counters["ratio"] = double(RawBytes(f)) / double(coded);
  state.counters["frames_per_s"] = benchmark::Counter(double(f.size()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PngEncode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  for (auto _ : state)
    for (const auto& d : f) benchmark::DoNotOptimize(Png(d));
  Report(state, f, Total(f, Png));
}

void BM_PngDecode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  std::vector<std::vector<uint8_t>> enc;
  for (const auto& d : f) enc.push_back(Png(d));
  for (auto _ : state)
    for (const auto& e : enc) benchmark::DoNotOptimize(cv::imdecode(e, cv::IMREAD_UNCHANGED));
  Report(state, f, Total(f, Png));
}

void BM_ZstdEncode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  for (auto _ : state)
    for (const auto& d : f) benchmark::DoNotOptimize(Zstd(d));
  Report(state, f, Total(f, Zstd));
}

void BM_ZstdDecode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  std::vector<std::vector<uint8_t>> enc;
  for (const auto& d : f) enc.push_back(Zstd(d));
  std::vector<uint8_t> out(f[0].data.size() * 2);
  for (auto _ : state)
    for (const auto& e : enc) benchmark::DoNotOptimize(ZSTD_decompress(out.data(), out.size(), e.data(), e.size()));
  Report(state, f, Total(f, Zstd));
}

void OursVsPeers(benchmark::State& state, const std::vector<DepthImage>& f) {
  size_t ours = Total(f, hair::EncodeDepthLossless);
  Report(state, f, ours);
  state.counters["vs_png_ratio"] = double(Total(f, Png)) / double(ours);
  state.counters["vs_zstd_ratio"] = double(Total(f, Zstd)) / double(ours);
}

void BM_OursEncode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  for (auto _ : state)
    for (const auto& d : f) benchmark::DoNotOptimize(hair::EncodeDepthLossless(d));
  OursVsPeers(state, f);
}

void BM_OursDecode(benchmark::State& state) {
  const auto& f = Frames(int(state.range(0)));
  if (f.empty()) return state.SkipWithError("kinect_frames not found: set HAIR_TEST_DATA");
  std::vector<std::vector<uint8_t>> enc;
  for (const auto& d : f) enc.push_back(hair::EncodeDepthLossless(d));
  for (auto _ : state)
    for (const auto& e : enc) {
      auto r = hair::DecodeDepthLossless(e, 1e-3);
      if (!r.ok()) return state.SkipWithError(r.status().ToString().c_str());
      benchmark::DoNotOptimize(r);
    }
  OursVsPeers(state, f);
}

// Argument 0: the real Kinect frames; 1: simulated station frames.
BENCHMARK(BM_PngEncode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ZstdEncode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursEncode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PngDecode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ZstdDecode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursDecode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
