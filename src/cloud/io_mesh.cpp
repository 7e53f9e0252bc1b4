// PLACEHOLDER until the mesh helper lands STL/OBJ and sampling.
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
PointCloud read_stl(const std::filesystem::path& path, ReadReport*) { fail(path, "STL reader not built yet"); }
void write_stl(const std::filesystem::path& path, const PointCloud&, Encoding) { fail(path, "STL writer not built yet"); }
PointCloud read_obj(const std::filesystem::path& path, ReadReport*) { fail(path, "OBJ reader not built yet"); }
void write_obj(const std::filesystem::path& path, const PointCloud&) { fail(path, "OBJ writer not built yet"); }
PointCloud sample_mesh(const PointCloud&, const MeshSampleParams&) { fail("mesh sampling not built yet"); }
}
