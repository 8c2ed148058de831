// The surface frame: area-weighted centroid, max and RMS radius (reference/hsd.md, step 1).
#include <algorithm>
#include <cmath>
#include <vector>

#include "distinct/mesh.h"

namespace distinct {

Result<SurfaceFrame> surface_frame(const Mesh& mesh) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  SurfaceFrame f;
  double c[3] = {0, 0, 0};
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const double area = triangle_area(mesh, t);
    f.area += area;
    for (int k = 0; k < 3; ++k)
      c[k] += area * (double(mesh.vertices[mesh.triangles[t][0]][k]) + mesh.vertices[mesh.triangles[t][1]][k] +
                      mesh.vertices[mesh.triangles[t][2]][k]) / 3.0;
  }
  for (int k = 0; k < 3; ++k) f.centre[k] = c[k] / f.area;

  // Second moment about the centre, integrated exactly over each triangle:
  // integral |p - c|^2 dA = area/6 * (|a|^2+|b|^2+|c|^2 + a.b + b.c + c.a) with a, b, c relative to c.
  double moment = 0;
  std::vector<char> used(mesh.vertices.size(), 0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    double p[3][3];
    for (int i = 0; i < 3; ++i) {
      used[mesh.triangles[t][i]] = 1;
      for (int k = 0; k < 3; ++k) p[i][k] = mesh.vertices[mesh.triangles[t][i]][k] - f.centre[k];
    }
    auto dot = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    const double s = dot(p[0], p[0]) + dot(p[1], p[1]) + dot(p[2], p[2]) + dot(p[0], p[1]) + dot(p[1], p[2]) +
                     dot(p[2], p[0]);
    moment += triangle_area(mesh, t) * s / 6.0;
  }
  f.radius_rms = std::sqrt(moment / f.area);
  double r2 = 0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (!used[v]) continue;
    double d2 = 0;
    for (int k = 0; k < 3; ++k) d2 += (mesh.vertices[v][k] - f.centre[k]) * (mesh.vertices[v][k] - f.centre[k]);
    r2 = std::max(r2, d2);
  }
  f.radius_max = std::sqrt(r2);
  return f;
}

}  // namespace distinct
