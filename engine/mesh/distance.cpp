// Point-to-surface distances: the closest point on a triangle (Ericson, "Real-Time Collision
// Detection", 2005, Sec. 5.1.5), and one-sided distances from points to a whole mesh, for the
// demo's part lookup and the simplification error (paper Sec. 6.1).
#include <array>
#include <cmath>
#include <limits>

#include "distinct/mesh.h"
#include "util/parallel.h"

namespace distinct {

double point_triangle_d2(const Mesh& m, std::size_t t, const Vec3& p) {
  auto v = [&](int k) { return m.vertices[m.triangles[t][k]]; };
  const Vec3 a = v(0), b = v(1), c = v(2);
  auto sub = [](const Vec3& x, const Vec3& y) { return std::array<double, 3>{double(x[0]) - y[0], double(x[1]) - y[1], double(x[2]) - y[2]}; };
  auto dot = [](const std::array<double, 3>& x, const std::array<double, 3>& y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  const auto ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  std::array<double, 3> q;
  auto at = [&](double u, double w) {
    return std::array<double, 3>{a[0] + u * ab[0] + w * ac[0], a[1] + u * ab[1] + w * ac[1], a[2] + u * ab[2] + w * ac[2]};
  };
  if (d1 <= 0 && d2 <= 0) q = at(0, 0);
  else {
    const auto bp = sub(p, b);
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    const auto cp = sub(p, c);
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    if (d3 >= 0 && d4 <= d3) q = at(1, 0);
    else if (d6 >= 0 && d5 <= d6) q = at(0, 1);
    else if (vc <= 0 && d1 >= 0 && d3 <= 0) q = at(d1 / (d1 - d3), 0);
    else if (vb <= 0 && d2 >= 0 && d6 <= 0) q = at(0, d2 / (d2 - d6));
    else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
      const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
      q = at(1 - w, w);
    } else {
      const double den = 1 / (va + vb + vc);
      q = at(vb * den, vc * den);
    }
  }
  const double x = p[0] - q[0], y = p[1] - q[1], z = p[2] - q[2];
  return x * x + y * y + z * z;
}

std::vector<double> distances_to_surface(std::span<const Vec3> points, const Mesh& to, unsigned threads) {
  std::vector<double> out(points.size(), std::numeric_limits<double>::infinity());
  detail::parallel_for(points.size(), threads, 256, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t t = 0; t < to.triangles.size(); ++t) best = std::min(best, point_triangle_d2(to, t, points[i]));
      out[i] = std::sqrt(best);
    }
  });
  return out;
}

}  // namespace distinct
