// PLACEHOLDER until the text helper lands its reader/writer.
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
PointCloud read_text(const std::filesystem::path& path, const TextReadOptions&, ReadReport*) { fail(path, "text reader not built yet"); }
void write_text(const std::filesystem::path& path, const PointCloud&) { fail(path, "text writer not built yet"); }
}
