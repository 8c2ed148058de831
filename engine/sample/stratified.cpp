// Stratified area-proportional surface sampling, paper Sec. 3.1 ("random sampling with
// respect to surface area"), in two O(n) stages: (1) the cumulative-area line of the
// triangles is cut into `count` equal strata and one uniform point in each stratum picks a
// triangle, so a triangle gets its expected share count*area/total within +-1 per stratum
// boundary; (2) a uniform point inside the picked triangle (Turk 1990: sqrt warping of two
// uniforms onto barycentric coordinates).
#include <cmath>
#include <string>
#include <vector>

#include "distinct/sample.h"
#include "util/random.h"

namespace distinct {

Result<std::vector<SurfacePoint>> sample_surface(const Mesh& mesh, const SamplingOptions& options) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  if (options.count == 0 || options.count > kMaxRegionPoints)
    return Status(ErrorCode::invalid_argument, "point count must be 1 to " + std::to_string(kMaxRegionPoints));
  const std::size_t nt = mesh.triangles.size();
  std::vector<double> cumulative(nt);
  double total = 0;
  for (std::size_t t = 0; t < nt; ++t) cumulative[t] = (total += triangle_area(mesh, t));

  detail::SplitMix64 rng(options.seed);
  std::vector<SurfacePoint> points;
  points.reserve(options.count);
  std::size_t t = 0;
  for (std::uint32_t k = 0; k < options.count; ++k) {
    const double target = (k + rng.uniform()) / options.count * total;  // strata are increasing
    while (t + 1 < nt && cumulative[t] <= target) ++t;
    const Triangle& tri = mesh.triangles[t];
    const Vec3& a = mesh.vertices[tri[0]];
    const Vec3& b = mesh.vertices[tri[1]];
    const Vec3& c = mesh.vertices[tri[2]];
    const double s = std::sqrt(rng.uniform()), r = rng.uniform();
    const double wa = 1 - s, wb = s * (1 - r), wc = s * r;
    SurfacePoint p;
    double n[3];
    for (int i = 0; i < 3; ++i) {
      p.position[i] = static_cast<float>(wa * a[i] + wb * b[i] + wc * c[i]);
      const int j = (i + 1) % 3, l = (i + 2) % 3;
      n[i] = (double(b[j]) - a[j]) * (double(c[l]) - a[l]) - (double(b[l]) - a[l]) * (double(c[j]) - a[j]);
    }
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 3; ++i) p.normal[i] = static_cast<float>(len > 0 ? n[i] / len : (i == 2));
    p.triangle = static_cast<std::uint32_t>(t);
    points.push_back(p);
  }
  return points;
}

}  // namespace distinct
