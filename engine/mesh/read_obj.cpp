// Wavefront OBJ reader. Parsing is tinyobjloader's; it is lenient (a malformed number reads
// as 0, an out-of-range index is skipped or read out of bounds), so a first pass checks the
// `v` and `f` statements and reports the line of the first problem. Polygons are
// fan-triangulated by MeshBuilder like every other format. Materials are not loaded.
#include <sstream>
#include <string>
#include <vector>

#include <tiny_obj_loader.h>

#include "mesh/builder.h"
#include "mesh/readers.h"
#include "util/text.h"
#include "util/failure.h"

namespace distinct::detail {
namespace {

// Checks every v and f statement; fails with the line of the first problem.
void check_statements(std::string_view bytes, const MeshBuilder& builder, const ReadLimits& limits) {
  LineReader lines(bytes);
  std::string_view line, token;
  std::int64_t vertices = 0;
  std::int64_t max_index = 0;
  std::size_t max_index_line = 0;
  while (lines.next(line)) {
    line = strip_comment(line);
    if (!next_token(line, token)) continue;
    const Where here{"line", lines.line_number()};
    if (token == "v") {
      for (int k = 0; k < 3; ++k) {
        double c;
        if (!next_token(line, token)) builder.error(here, "vertex has fewer than 3 coordinates");
        if (!parse_double(token, c)) builder.error(here, "coordinate " + quoted(token) + " is not a number");
        if (!std::isfinite(c)) builder.error(here, "vertex has a non-finite coordinate");
      }
      if (static_cast<std::size_t>(++vertices) > limits.max_vertices)
        fail(ErrorCode::resource_limit, "more than " + std::to_string(limits.max_vertices) + " vertices");
    } else if (token == "f") {
      int corners = 0;
      while (next_token(line, token)) {
        std::string_view vidx = token.substr(0, token.find('/'));
        std::int64_t i;
        if (!parse_i64(vidx, i)) builder.error(here, "face index " + quoted(token) + " is not an integer");
        if (i == 0) builder.error(here, "face index 0 (OBJ indices start at 1)");
        if (i < 0 && -i > vertices)
          builder.error(here, "relative face index " + std::to_string(i) + " reaches before the first vertex");
        if (i > max_index) {
          max_index = i;
          max_index_line = lines.line_number();
        }
        ++corners;
      }
      if (corners == 0) builder.error(here, "face without indices");
    }
  }
  if (max_index > vertices)
    builder.error(Where{"line", max_index_line}, "face index " + std::to_string(max_index) + " out of range (" +
                                                     std::to_string(vertices) + " vertices)");
}

}  // namespace

bool looks_like_obj(std::string_view bytes) {
  LineReader lines(bytes);
  std::string_view line, token;
  for (int n = 0; n < 200 && lines.next(line); ++n) {
    line = strip_comment(line);
    if (!next_token(line, token)) continue;
    if (token == "v" || token == "f" || token == "vn" || token == "vt" || token == "o" || token == "g" ||
        token == "mtllib" || token == "usemtl" || token == "s")
      return true;
    return false;
  }
  return false;
}

Mesh read_obj(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report) {
  MeshBuilder builder(name, limits, report);
  check_statements(bytes, builder, limits);

  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  std::istringstream in{std::string(bytes)};
  if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &in, nullptr, /*triangulate=*/false))
    fail(ErrorCode::parse_error, name + ": " + (err.empty() ? "tinyobjloader failed" : err));
  if (!warn.empty()) {
    ++report.warnings;
    if (report.notes.size() < 4) report.notes.push_back(warn.substr(0, 200));
  }

  const std::size_t nv = attrib.vertices.size() / 3;
  builder.reserve(nv, 0);
  for (std::size_t v = 0; v < nv; ++v)
    builder.add_vertex(attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2],
                       Where{"vertex", v + 1});
  std::vector<std::uint64_t> corners;
  for (const tinyobj::shape_t& shape : shapes) {
    std::size_t offset = 0;
    for (std::size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const std::size_t n = shape.mesh.num_face_vertices[f];
      corners.clear();
      for (std::size_t k = 0; k < n; ++k) {
        const int idx = shape.mesh.indices[offset + k].vertex_index;
        if (idx < 0) builder.error(Where{"face", f + 1}, "unresolved vertex index in shape " + quoted(shape.name));
        corners.push_back(static_cast<std::uint64_t>(idx));
      }
      offset += n;
      builder.add_polygon(corners, Where{"face", f + 1});
    }
  }
  return builder.finish();
}

}  // namespace distinct::detail
