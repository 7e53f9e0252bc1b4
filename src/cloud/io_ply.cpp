// PLACEHOLDER until the PLY helper lands its reader/writer.
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
PointCloud read_ply(const std::filesystem::path& path, ReadReport*) { fail(path, "PLY reader not built yet"); }
void write_ply(const std::filesystem::path& path, const PointCloud&, Encoding) { fail(path, "PLY writer not built yet"); }
}
