// Preprocessing stages on a synthetic radome (cleanpath synth: ogive 1200 x 900 mm, 0.3 mm noise,
// 1 % outliers): voxel grid (3 mm), statistical outlier removal (k 50, 1 sigma), and the neighbour
// engine alone; the outlier removal also with the AVX-512 kernels switched off (the SSE2 path a CPU
// without AVX-512F runs; same results). Peer comparison (PCL, Open3D): bench/peers/preprocess; results in BENCHMARK.md.
//   bench_preprocess [--points N] [benchmark flags]
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <map>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/preprocess/neighbours.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "preprocess/simd.hpp"

namespace {

std::size_t g_points = 2000000;

const cleanpath::PointCloud& radome() {
  static const cleanpath::PointCloud c = [] {
    cleanpath::SynthParams p;
    p.points = g_points;
    p.noise_mm = 0.3;
    p.outliers = 0.01;
    p.seed = 1;
    return cleanpath::synth_radome(p).cloud;
  }();
  return c;
}

const cleanpath::PointCloud& voxelised() {
  static const cleanpath::PointCloud c = cleanpath::voxel_grid(radome(), {});
  return c;
}

void BM_VoxelGrid(benchmark::State& st) {
  const auto& c = radome();
  for (auto _ : st) benchmark::DoNotOptimize(cleanpath::voxel_grid(c, {}).size());
  st.counters["points"] = static_cast<double>(c.size());
}

void BM_OutlierRemoval(benchmark::State& st) {
  const auto& c = voxelised();
  for (auto _ : st) benchmark::DoNotOptimize(cleanpath::remove_statistical_outliers(c, {}).size());
  st.counters["points"] = static_cast<double>(c.size());
}

void BM_OutlierRemovalSse2(benchmark::State& st) {
  const auto& c = voxelised();
  const bool before = cleanpath::detail::set_avx512_enabled(false);
  for (auto _ : st) benchmark::DoNotOptimize(cleanpath::remove_statistical_outliers(c, {}).size());
  cleanpath::detail::set_avx512_enabled(before);
  st.counters["points"] = static_cast<double>(c.size());
  st.counters["avx512_available"] = before ? 1 : 0;
}

void BM_Preprocess(benchmark::State& st) {
  const auto& c = radome();
  for (auto _ : st) benchmark::DoNotOptimize(cleanpath::preprocess(c, {}).cloud.size());
}

void BM_IndexBuild(benchmark::State& st) {
  const auto& c = voxelised();
  for (auto _ : st) benchmark::DoNotOptimize(cleanpath::NeighbourIndex(c).cell_mm());
}

void BM_KnnAll(benchmark::State& st) {
  const auto& c = voxelised();
  const cleanpath::NeighbourIndex index(c);
  for (auto _ : st) benchmark::DoNotOptimize(index.knn_all(static_cast<std::size_t>(st.range(0))).index.data());
}

BENCHMARK(BM_VoxelGrid)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OutlierRemoval)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OutlierRemovalSse2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Preprocess)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_IndexBuild)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_KnnAll)->Arg(10)->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--points") == 0) {
      g_points = std::strtoull(argv[i + 1], nullptr, 10);
      for (int j = i; j + 2 < argc + 1; ++j) argv[j] = argv[j + 2];
      argc -= 2;
      break;
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
