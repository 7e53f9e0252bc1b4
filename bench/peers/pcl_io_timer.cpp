// Peer timing: PCL 1.13's loaders and writers on the same files cleanpath's bench_io reads.
// Built by bench/peers/io against libpcl-dev (never part of the cleanpath build).
//   pcl_io_timer FILE...   prints: file, points, best read s, best write s (of 3)
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    const bool ply = f.size() > 4 && f.substr(f.size() - 4) == ".ply";
    double best_r = 1e30, best_w = 1e30;
    std::size_t n = 0;
    for (int rep = 0; rep < 3; ++rep) {
      pcl::PointCloud<pcl::PointNormal> cloud;  // our files carry normals: read them too
      auto t0 = std::chrono::steady_clock::now();
      const int rc = ply ? pcl::io::loadPLYFile(f, cloud) : pcl::io::loadPCDFile(f, cloud);
      auto t1 = std::chrono::steady_clock::now();
      if (rc != 0) { std::fprintf(stderr, "PCL failed to read %s\n", f.c_str()); return 1; }
      n = cloud.size();
      const std::string out = "/tmp/cleanpath-bench-io/pcl-out" + std::string(ply ? ".ply" : ".pcd");
      auto t2 = std::chrono::steady_clock::now();
      if (ply) pcl::io::savePLYFileBinary(out, cloud); else pcl::io::savePCDFileBinary(out, cloud);
      auto t3 = std::chrono::steady_clock::now();
      best_r = std::min(best_r, std::chrono::duration<double>(t1 - t0).count());
      best_w = std::min(best_w, std::chrono::duration<double>(t3 - t2).count());
    }
    std::printf("%s %zu %.4f %.4f\n", f.c_str(), n, best_r, best_w);
  }
  return 0;
}
