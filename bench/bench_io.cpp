// Read/write throughput of cleanpath's binary PLY and PCD (and the text reader), from page cache.
//   bench_io                       synthetic 2 M and 20 M point clouds, written to $TMPDIR
//   bench_io --files a.ply b.pcd   given files (read, and write back to $TMPDIR)
// Google Benchmark flags (--benchmark_repetitions=...) pass through. bench/peers/io runs this
// beside PCL and Open3D on the same files; see BENCHMARK.md.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"

namespace fs = std::filesystem;
using namespace cleanpath;

namespace {

fs::path tmp_dir() {
  const char* t = std::getenv("TMPDIR");
  fs::path d = fs::path(t && *t ? t : "/tmp") / "cleanpath-bench-io";
  fs::create_directories(d);
  return d;
}

PointCloud shell(std::size_t n) {
  PointCloud c;
  c.positions.resize(n);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (auto& p : c.positions) {
    const float z = 1000.f * u(rng), a = 6.2831853f * u(rng), r = 450.f * std::sqrt(1.f - z / 1000.f);
    p = {r * std::cos(a), r * std::sin(a), z};
  }
  return c;
}

std::size_t bytes_of(const fs::path& p) { return static_cast<std::size_t>(fs::file_size(p)); }

void register_file(const fs::path& file) {
  const std::string name = file.filename().string();
  benchmark::RegisterBenchmark(("read/" + name).c_str(), [file](benchmark::State& st) {
    std::size_t pts = 0;
    for (auto _ : st) {
      ReadOptions o;
      o.units = Units::mm;
      PointCloud c = read_cloud(file, o);
      pts = c.size();
      benchmark::DoNotOptimize(c.positions.data());
    }
    st.SetBytesProcessed(static_cast<int64_t>(st.iterations() * bytes_of(file)));
    st.counters["points"] = static_cast<double>(pts);
  })->Unit(benchmark::kMillisecond)->UseRealTime();

  ReadOptions o;
  o.units = Units::mm;
  auto cloud = std::make_shared<PointCloud>(read_cloud(file, o));
  const fs::path out = tmp_dir() / ("out-" + name);
  benchmark::RegisterBenchmark(("write/" + name).c_str(), [cloud, out](benchmark::State& st) {
    for (auto _ : st) write_cloud(out, *cloud);
    st.SetBytesProcessed(static_cast<int64_t>(st.iterations() * bytes_of(out)));
  })->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<fs::path> files;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--files") {
      while (i + 1 < argc && argv[i + 1][0] != '-') files.emplace_back(argv[++i]);
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (files.empty()) {
    for (std::size_t n : {2'000'000ul, 20'000'000ul}) {
      const PointCloud c = shell(n);
      const std::string stem = "shell-" + std::to_string(n / 1'000'000) + "M";
      for (const char* ext : {".ply", ".pcd"}) {
        const fs::path f = tmp_dir() / (stem + ext);
        write_cloud(f, c);
        files.push_back(f);
      }
    }
  }
  for (const auto& f : files) register_file(f);
  int rargc = static_cast<int>(rest.size());
  benchmark::Initialize(&rargc, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
