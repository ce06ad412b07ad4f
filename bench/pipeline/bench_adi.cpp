// ADI timing on the real KITTI object scan 000001 (120,268 points, 1242x375).
// Run: bench_pipeline_adi --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <filesystem>

#include <benchmark/benchmark.h>

#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/lidar.h"

using namespace vilrt::pipeline;

namespace {
struct Frame {
  std::vector<LidarPoint> pts;
  KittiCalib calib;
  cv::Size size{1242, 375};
  Frame() {
    const std::filesystem::path d(VILRT_DATA_DIR);
    pts = read_kitti_velodyne(d / "kitti_object/velodyne/000001.bin");
    calib = read_kitti_calib(d / "kitti_object/calib/000001.txt");
  }
};
const Frame& frame() {
  static const Frame f;
  return f;
}
AdiOptions opts(const benchmark::State& s) {
  AdiOptions o;
  o.num_threads = static_cast<int>(s.range(0));
  return o;
}
}  // namespace

static void BM_AdiTotal(benchmark::State& s) {
  const Frame& f = frame();
  const AdiOptions o = opts(s);
  for (auto _ : s) benchmark::DoNotOptimize(compute_adi(f.pts, f.calib, f.size, o));
  s.SetLabel(std::to_string(f.pts.size()) + " points");
}
// Streaming use: one AdiComputer reused frame after frame (what a Pipeline does).
static void BM_AdiComputer(benchmark::State& s) {
  const Frame& f = frame();
  AdiComputer c(opts(s));
  for (auto _ : s) benchmark::DoNotOptimize(c.compute(f.pts, f.calib, f.size).data);
  s.SetLabel(std::to_string(f.pts.size()) + " points");
}
static void BM_AdiProject(benchmark::State& s) {
  const Frame& f = frame();
  const AdiOptions o = opts(s);
  const auto M = f.calib.velo_to_image();
  for (auto _ : s) benchmark::DoNotOptimize(project_to_sparse_height(f.pts, M, f.size, o));
}
static void BM_AdiInterpolate(benchmark::State& s) {
  const Frame& f = frame();
  const AdiOptions o = opts(s);
  const SparseHeight sp = project_to_sparse_height(f.pts, f.calib.velo_to_image(), f.size, o);
  for (auto _ : s) benchmark::DoNotOptimize(interpolate_heights(sp, o));
  s.SetLabel(std::to_string(sp.pixels_observed) + " observed pixels");
}
static void BM_AdiGradient(benchmark::State& s) {
  const Frame& f = frame();
  const AdiOptions o = opts(s);
  const DenseHeight d = interpolate_heights(project_to_sparse_height(f.pts, f.calib.velo_to_image(), f.size, o), o);
  for (auto _ : s) benchmark::DoNotOptimize(altitude_gradient(d, o));
}
static void BM_AdiNormalize(benchmark::State& s) {
  const Frame& f = frame();
  const AdiOptions o = opts(s);
  const cv::Mat a = altitude_gradient(
      interpolate_heights(project_to_sparse_height(f.pts, f.calib.velo_to_image(), f.size, o), o), o);
  for (auto _ : s) benchmark::DoNotOptimize(normalize_gradient(a, o));
}

BENCHMARK(BM_AdiComputer)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AdiTotal)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AdiProject)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AdiInterpolate)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AdiGradient)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AdiNormalize)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
