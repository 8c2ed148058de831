// Assembles a Mesh from parsed vertices and polygons, shared by every reader: validates
// coordinates and indices, fan-triangulates polygons, drops zero-area triangles.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "distinct/mesh.h"

namespace distinct::detail {

// Where in the file a datum came from, for error messages: "line 12" or "byte offset 340".
struct Where {
  const char* unit;  // "line" or "byte offset"
  std::size_t at;
};

class MeshBuilder {
 public:
  MeshBuilder(const std::string& name, const ReadLimits& limits, LoadReport& report)
      : name_(name), limits_(limits), report_(report) {}

  // Fails (parse_error) with the file name and place.
  [[noreturn]] void error(Where where, const std::string& what) const;

  // Checks a count claimed by a header against the limits and against `max_possible` (what the
  // rest of the file could hold at minimum size per element), before anything is allocated.
  void check_count(const char* what, std::uint64_t count, std::uint64_t max_possible,
                   std::size_t limit, Where where) const;

  void reserve(std::size_t vertices, std::size_t faces);
  void add_vertex(double x, double y, double z, Where where);
  // Adds one polygon of vertex indices (0-based); fewer than 3 corners counts as degenerate.
  void add_polygon(std::span<const std::uint64_t> corners, Where where);
  std::size_t vertex_count() const { return mesh_.vertices.size(); }

  // Drops zero-area triangles; fails when none is left.
  Mesh finish();

 private:
  const std::string& name_;
  const ReadLimits& limits_;
  LoadReport& report_;
  Mesh mesh_;
};

}  // namespace distinct::detail
