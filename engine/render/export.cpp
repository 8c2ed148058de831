// Coloured meshes (paper Figs. 1, 4-9): Moreland's cool-to-warm colour map (ISVC 2009) and PLY /
// CSV export of per-vertex values, written atomically (temporary file, then rename).
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "distinct/render.h"
#include "util/atomic_file.h"

namespace distinct {
namespace {

// matplotlib's "coolwarm" (Moreland 2009) at t = 0, 1/8, ..., 1.
constexpr std::array<std::array<double, 3>, 9> kCoolWarm{{{59, 76, 192},
                                                          {98, 130, 234},
                                                          {141, 176, 254},
                                                          {184, 208, 249},
                                                          {221, 221, 221},
                                                          {245, 196, 173},
                                                          {244, 154, 123},
                                                          {222, 96, 77},
                                                          {180, 4, 38}}};

template <class T>
void put(std::ostream& out, T v) {
  // PLY binary_little_endian; the engine targets little-endian machines (as its blobs do).
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace

std::pair<double, double> value_range(std::span<const float> values) {
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  for (float v : values)
    if (!std::isnan(v)) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
  return lo <= hi ? std::pair{lo, hi} : std::pair{0.0, 1.0};
}

Rgb cool_warm(double t) {
  if (std::isnan(t)) return {150, 170, 150};
  t = std::clamp(t, 0.0, 1.0) * double(kCoolWarm.size() - 1);
  const std::size_t i = std::min<std::size_t>(std::size_t(t), kCoolWarm.size() - 2);
  const double f = t - double(i);
  Rgb c;
  std::uint8_t* out[3] = {&c.r, &c.g, &c.b};
  for (int k = 0; k < 3; ++k) *out[k] = std::uint8_t(std::lround(kCoolWarm[i][k] * (1 - f) + kCoolWarm[i + 1][k] * f));
  return c;
}

Status write_colored_ply(const std::string& path, const Mesh& mesh, std::span<const float> values, double lo, double hi,
                         const std::string& property) {
  if (values.size() != mesh.vertices.size())
    return Status(ErrorCode::invalid_argument, path + ": " + std::to_string(values.size()) + " values for " +
                                                   std::to_string(mesh.vertices.size()) + " vertices");
  return detail::write_atomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment distinct: per-vertex " << property
        << ", coloured by Moreland's cool-to-warm map over [" << lo << ", " << hi << "]\n"
        << "element vertex " << mesh.vertices.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
        << "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float " << property << "\n"
        << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      for (float x : mesh.vertices[v]) put(out, x);
      const Rgb c = cool_warm(normalized(values[v], lo, hi));
      put(out, c.r);
      put(out, c.g);
      put(out, c.b);
      put(out, values[v]);
    }
    for (const Triangle& t : mesh.triangles) {
      put(out, std::uint8_t(3));
      for (std::uint32_t i : t) put(out, std::int32_t(i));
    }
  });
}

Status write_vertex_csv(const std::string& path, const Mesh& mesh, std::span<const float> values, const std::string& property) {
  if (values.size() != mesh.vertices.size())
    return Status(ErrorCode::invalid_argument, path + ": " + std::to_string(values.size()) + " values for " +
                                                   std::to_string(mesh.vertices.size()) + " vertices");
  return detail::write_atomically(path, [&](std::ostream& out) {
    out << "vertex,x,y,z," << property << "\n";
    out.precision(9);
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      out << v << ',' << mesh.vertices[v][0] << ',' << mesh.vertices[v][1] << ',' << mesh.vertices[v][2] << ',';
      if (!std::isnan(values[v])) out << values[v];
      out << '\n';
    }
  });
}

}  // namespace distinct
