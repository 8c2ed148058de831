// Mesh assembly and validation shared by the OBJ, OFF and PLY readers.
#include "mesh/builder.h"

#include <cmath>

#include "util/failure.h"

namespace distinct::detail {

void MeshBuilder::error(Where where, const std::string& what) const {
  fail(ErrorCode::parse_error, name_ + ": " + where.unit + " " + std::to_string(where.at) + ": " + what);
}

void MeshBuilder::check_count(const char* what, std::uint64_t count, std::uint64_t max_possible,
                              std::size_t limit, Where where) const {
  if (count > max_possible)
    error(where, "header claims " + std::to_string(count) + " " + what + " but the file can hold at most " +
                     std::to_string(max_possible));
  if (count > limit)
    fail(ErrorCode::resource_limit, name_ + ": header claims " + std::to_string(count) + " " + what +
                                        ", more than the limit of " + std::to_string(limit));
}

void MeshBuilder::reserve(std::size_t vertices, std::size_t faces) {
  mesh_.vertices.reserve(vertices);
  mesh_.triangles.reserve(faces);
}

void MeshBuilder::add_vertex(double x, double y, double z, Where where) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
    error(where, "vertex " + std::to_string(mesh_.vertices.size()) + " has a non-finite coordinate");
  constexpr double kMax = 1e30;  // keeps squared distances finite in float
  if (std::fabs(x) > kMax || std::fabs(y) > kMax || std::fabs(z) > kMax)
    error(where, "vertex " + std::to_string(mesh_.vertices.size()) + " has a coordinate beyond 1e30");
  if (mesh_.vertices.size() >= limits_.max_vertices)
    fail(ErrorCode::resource_limit, name_ + ": more than " + std::to_string(limits_.max_vertices) + " vertices");
  mesh_.vertices.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
}

void MeshBuilder::add_polygon(std::span<const std::uint64_t> corners, Where where) {
  ++report_.faces_read;
  for (std::uint64_t c : corners)
    if (c >= mesh_.vertices.size())
      error(where, "face index " + std::to_string(c) + " out of range (" +
                       std::to_string(mesh_.vertices.size()) + " vertices)");
  if (corners.size() < 3) {
    ++report_.degenerate_dropped;
    return;
  }
  if (corners.size() > 3) ++report_.polygons_split;
  if (mesh_.triangles.size() + corners.size() - 2 > limits_.max_faces)
    fail(ErrorCode::resource_limit, name_ + ": more than " + std::to_string(limits_.max_faces) + " triangles");
  for (std::size_t k = 1; k + 1 < corners.size(); ++k)
    mesh_.triangles.push_back({static_cast<std::uint32_t>(corners[0]), static_cast<std::uint32_t>(corners[k]),
                               static_cast<std::uint32_t>(corners[k + 1])});
}

Mesh MeshBuilder::finish() {
  std::size_t kept = 0;
  for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
    const Triangle& tri = mesh_.triangles[t];
    bool repeated = tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2];
    if (repeated || !(triangle_area(mesh_, t) > 0)) {
      ++report_.degenerate_dropped;
      continue;
    }
    mesh_.triangles[kept++] = tri;
  }
  mesh_.triangles.resize(kept);
  mesh_.triangles.shrink_to_fit();
  if (mesh_.triangles.empty())
    fail(ErrorCode::parse_error, name_ + ": no faces (" + std::to_string(report_.faces_read) +
                                     " read, none of nonzero area)");
  return std::move(mesh_);
}

}  // namespace distinct::detail
