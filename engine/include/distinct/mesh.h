// Triangle meshes: reading OBJ, OFF and PLY files, and the surface frame (centre, radius)
// every later stage normalizes by. Paper Sec. 3.1; normalization per reference/hsd.md.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "distinct/status.h"

namespace distinct {

using Vec3 = std::array<float, 3>;
using Vec3d = std::array<double, 3>;
using Triangle = std::array<std::uint32_t, 3>;

// An indexed triangle soup. No manifoldness or orientation is assumed.
struct Mesh {
  std::vector<Vec3> vertices;       // positions, all finite
  std::vector<Triangle> triangles;  // indices into `vertices`, each triangle of nonzero area
};

enum class MeshFormat { unknown, obj, off, ply };

// Returns "obj", "off", "ply" or "unknown".
const char* mesh_format_name(MeshFormat format);

// What reading a file found, beyond the mesh itself.
struct LoadReport {
  MeshFormat format = MeshFormat::unknown;  // detected format
  std::size_t faces_read = 0;               // faces (polygons) in the file
  std::size_t polygons_split = 0;           // faces with more than 3 corners, fan-triangulated
  std::size_t degenerate_dropped = 0;       // zero-area triangles (incl. repeated corners) dropped
  std::size_t warnings = 0;                 // other recoverable oddities (see `notes`)
  std::vector<std::string> notes;           // human-readable warnings, at most a few
};

// Limits that keep a hostile file from exhausting memory. Header counts larger than the file
// could possibly hold are rejected before any allocation regardless of these.
struct ReadLimits {
  std::size_t max_vertices = 50'000'000;  // vertices per mesh
  std::size_t max_faces = 100'000'000;    // triangles per mesh (after triangulation)
  std::size_t max_file_bytes = std::size_t{4} << 30;  // 4 GiB
};

// Reads a mesh file. The format is detected from the content ("ply", "OFF"/"NOFF"/"COFF"...,
// OBJ statements) and, when the content is ambiguous, from the extension. Polygons are
// fan-triangulated; zero-area triangles are dropped and counted in `report`.
// Errors: not_found / io_error (cannot read), parse_error (malformed, with line or byte offset),
// not_supported (e.g. binary OFF), resource_limit, invalid_argument (no faces left).
Result<Mesh> read_mesh(const std::string& path, LoadReport* report = nullptr,
                       const ReadLimits& limits = {});

// Same as read_mesh, from bytes in memory. `name` is used in error messages and, when `format`
// is unknown and the content is ambiguous, its extension decides.
Result<Mesh> parse_mesh(std::string_view bytes, const std::string& name,
                        MeshFormat format = MeshFormat::unknown, LoadReport* report = nullptr,
                        const ReadLimits& limits = {});

// Writes an ASCII OFF file. Errors: io_error.
Status write_off(const Mesh& mesh, const std::string& path);

// Squared distance from p to triangle t of m (its closest point; REQUIRES: t < triangles).
double point_triangle_d2(const Mesh& m, std::size_t t, const Vec3& p);
// For each point, its distance to the closest point of `to`'s surface (brute force over the
// triangles, on `threads` threads; +infinity for a mesh without triangles).
std::vector<double> distances_to_surface(std::span<const Vec3> points, const Mesh& to, unsigned threads = 2);

// The normalization frame of a surface (reference/hsd.md):
//   centre      area-weighted centroid of the triangles;
//   radius_max  largest distance from the centre to a vertex: the paper's "radius of the entire
//               object", the unit of the region scales (0.25, 0.5, 1, 2);
//   radius_rms  RMS distance of the surface to the centre (area-weighted); the global
//               descriptor's unit (its sphere has radius 2 x radius_rms, as the reference code).
struct SurfaceFrame {
  Vec3d centre{0, 0, 0};
  double radius_max = 0;
  double radius_rms = 0;
  double area = 0;  // total surface area
};

// Errors: invalid_argument when check_mesh(mesh) fails.
Result<SurfaceFrame> surface_frame(const Mesh& mesh);

// Checks what every geometric stage relies on: at least one triangle, every vertex index in
// range, every vertex finite, a positive total area. Meshes from read_mesh always pass; the
// stages that take a Mesh (sampling, the frame, descriptors) call it themselves, so a
// hand-built mesh gets this error rather than undefined behaviour.
// Errors: invalid_argument naming the first problem found.
Status check_mesh(const Mesh& mesh);

// Area of triangle t of `mesh`; 0 when t or one of its vertex indices is out of range.
double triangle_area(const Mesh& mesh, std::size_t t);

}  // namespace distinct
