// PLACEHOLDER until the PCD helper lands its reader/writer.
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
PointCloud read_pcd(const std::filesystem::path& path, ReadReport*) { fail(path, "PCD reader not built yet"); }
void write_pcd(const std::filesystem::path& path, const PointCloud&, Encoding) { fail(path, "PCD writer not built yet"); }
}
