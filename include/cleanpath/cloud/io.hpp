#pragma once
// Reading and writing scans. The format is chosen by the file extension, or forced with
// ReadOptions::format / WriteOptions::format. Every reader:
//  - validates headers against the file size before allocating (a 1 KB file claiming 10^12 points
//    fails at once);
//  - throws cleanpath::Error naming the file, what is wrong and where (line N or byte N);
//  - refuses more than `max_points` points (vertices, triangles, mesh samples; ReadOptions,
//    CLI --max-points) with an Error, before allocating wherever the header gives the count
//    (PLY, PCD, PTS, binary STL) and as soon as the limit is passed otherwise (XYZ/CSV, OBJ, ASCII STL);
//  - drops points with NaN/Inf coordinates and counts them in ReadReport::non_finite_dropped;
//  - returns positions in the file's own unit; read_cloud() then converts to mm.
// Writers write atomically (temporary file + rename, see core/file.hpp).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

enum class Format { ply, pcd, text, stl, obj };
/// "ply", "pcd", "xyz" (also csv, pts, txt), "stl", "obj". Throws Error for anything else.
Format parse_format(const std::string& name);
std::string format_name(Format f);
/// The format implied by the extension of `path`; throws Error naming the file when unknown.
Format format_from_extension(const std::filesystem::path& path);

enum class Units { mm, m, in };
Units parse_units(const std::string& name);  ///< "mm", "m", "in"
double units_to_mm(Units u);                 ///< 1, 1000, 25.4

/// What a reader found, beyond the points themselves.
struct ReadReport {
  std::string format;                 ///< e.g. "ply binary_little_endian", "pcd binary_compressed"
  std::vector<std::string> fields;    ///< field / property names in file order
  std::uint64_t points_in_file = 0;   ///< records in the file (before dropping)
  std::uint64_t non_finite_dropped = 0;
  std::uint64_t faces_in_file = 0;    ///< mesh faces read (0 for a plain cloud)
  bool sampled_from_mesh = false;     ///< true when read_cloud() turned a mesh into points
  std::uint32_t width = 0, height = 0;  ///< PCD organized clouds (height > 1)
};

/// Default limit on the points of one input: 200 M points take about 2.4 GB as positions alone and
/// 7-10 GB through the filter (see DEVELOPERS.md, memory), more than a typical workstation holds.
inline constexpr std::uint64_t kDefaultMaxPoints = 200'000'000;

// ---- Text (XYZ / CSV / PTS) -------------------------------------------------------------------
struct TextReadOptions {
  /// Column meaning, e.g. {"x","y","z","r","g","b","i"}; "nx","ny","nz" for normals, "_" to skip.
  /// Empty: x y z, then r g b if there are >= 6 columns, then i if 7 (or 4: x y z i).
  std::vector<std::string> columns;
};

// ---- Mesh sampling ----------------------------------------------------------------------------
struct MeshSampleParams {
  double density_per_mm2 = 0.0;   ///< points per mm² of surface (used when > 0)
  std::size_t points = 0;         ///< total points (used when density is 0)
  // Neither set: 1 point per mm² (a 1 m radome gives ~2 M points).
  std::uint64_t seed = 1;
  std::uint64_t max_points = kDefaultMaxPoints;  ///< more samples than this is an Error
};

struct ReadOptions {
  std::optional<Format> format;   ///< override the extension
  std::optional<Units> units;     ///< unit of the file; unset = mm, with a warning if it looks like m
  TextReadOptions text;
  MeshSampleParams sample;        ///< how a mesh (STL, OBJ, PLY with faces) becomes points
  bool keep_mesh = false;         ///< return a mesh as a mesh (faces kept) instead of sampling it
  /// Refuse a file with more points (or mesh vertices, triangles, samples) than this (an Error
  /// naming the file and the count). Also applied to mesh sampling.
  std::uint64_t max_points = kDefaultMaxPoints;
};

enum class Encoding { ascii, binary, binary_big_endian, binary_compressed };

struct WriteOptions {
  std::optional<Format> format;   ///< override the extension
  Encoding encoding = Encoding::binary;  ///< ply: ascii|binary(little)|binary_big_endian; pcd: ascii|binary|binary_compressed
  Units units = Units::mm;        ///< unit written to the file
};

/// Reads any supported file into mm. Meshes are sampled area-uniformly unless options.keep_mesh.
/// Positions are float32: when the largest coordinate (in mm) makes their spacing coarser than
/// 0.01 mm (|c| >= 131 072 mm) it warns, coarser than 0.5 mm (|c| >= 8 388 608 mm) it throws
/// ("move the origin near the part"). A path that is not a regular file (a FIFO, /dev/stdin from
/// a pipe) is read to its end into memory, at most 1 KiB per point of max_points.
PointCloud read_cloud(const std::filesystem::path& path, const ReadOptions& options = {},
                      ReadReport* report = nullptr);
/// Writes a cloud (positions in mm) in the format of the extension / options.
void write_cloud(const std::filesystem::path& path, const PointCloud& cloud,
                 const WriteOptions& options = {});

// ---- Per-format entry points (positions in the file's own unit) ------------------------------
PointCloud read_ply(const std::filesystem::path& path, ReadReport* report = nullptr,
                      std::uint64_t max_points = kDefaultMaxPoints);
void write_ply(const std::filesystem::path& path, const PointCloud& cloud, Encoding encoding);

PointCloud read_pcd(const std::filesystem::path& path, ReadReport* report = nullptr,
                      std::uint64_t max_points = kDefaultMaxPoints);
void write_pcd(const std::filesystem::path& path, const PointCloud& cloud, Encoding encoding);

PointCloud read_text(const std::filesystem::path& path, const TextReadOptions& options = {},
                     ReadReport* report = nullptr, std::uint64_t max_points = kDefaultMaxPoints);
void write_text(const std::filesystem::path& path, const PointCloud& cloud);

PointCloud read_stl(const std::filesystem::path& path, ReadReport* report = nullptr,
                      std::uint64_t max_points = kDefaultMaxPoints);  ///< a mesh
void write_stl(const std::filesystem::path& path, const PointCloud& mesh, Encoding encoding);
PointCloud read_obj(const std::filesystem::path& path, ReadReport* report = nullptr,
                      std::uint64_t max_points = kDefaultMaxPoints);  ///< a mesh
void write_obj(const std::filesystem::path& path, const PointCloud& mesh);

/// Area-uniform random sampling of a triangle mesh: each sample picks a triangle with probability
/// proportional to its area, then a uniform point in it (sqrt-barycentric). Normals from the
/// face, colours interpolated when the mesh has them. Deterministic for a given seed.
PointCloud sample_mesh(const PointCloud& mesh, const MeshSampleParams& params);

}  // namespace cleanpath
