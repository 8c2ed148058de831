// Mesh saliency (Lee, Varshney, Jacobs, "Mesh Saliency", SIGGRAPH 2005), the importance
// measure the paper compares distinction with (Sec. 4.4, Sec. 5), as
// ../shared/reference/saliency.md outlines it:
//   1. mean curvature H at every vertex: here |cotangent Laplacian| / 2 over the barycentric
//      vertex area (Meyer et al. 2003), unsigned, since soup meshes have no consistent
//      orientation (the saliency paper used Taubin's estimator);
//   2. eps = 0.003 x bounding-box diagonal, sigma_i = {2, 3, 4, 5, 6} eps;
//   3. G(v, sigma) = Gaussian-weighted mean of H over the vertices within 2 sigma;
//   4. S_i = |G(v, sigma_i) - G(v, 2 sigma_i)|;
//   5. S_i normalised to [0, 1], then multiplied by (M - m)^2 with M its maximum and m the
//      mean of its other local maxima (a vertex not below any 1-ring neighbour);
//   6. saliency = sum_i S_i.
// Neighbours come from a uniform grid of cell 4 sigma_max, one pass per vertex accumulating
// all ten Gaussian sums.
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "distinct/retrieval.h"

namespace distinct {
namespace {

using V3 = std::array<double, 3>;
V3 sub(const Vec3& a, const Vec3& b) { return {double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]}; }
double dot3(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross3(const V3& a, const V3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }

}  // namespace

Result<std::vector<float>> mesh_saliency(const Mesh& mesh) {
  const std::size_t nv = mesh.vertices.size();
  if (nv == 0 || mesh.triangles.empty()) return Status(ErrorCode::invalid_argument, "saliency: the mesh has no triangles");
  for (const Triangle& t : mesh.triangles)
    for (std::uint32_t i : t)
      if (i >= nv) return Status(ErrorCode::invalid_argument, "saliency: a triangle indexes a missing vertex");
  // 1. Mean curvature by the cotangent Laplacian.
  std::vector<V3> lap(nv, {0, 0, 0});
  std::vector<double> area(nv, 0.0);
  for (const Triangle& t : mesh.triangles) {
    const V3 e01 = sub(mesh.vertices[t[1]], mesh.vertices[t[0]]), e02 = sub(mesh.vertices[t[2]], mesh.vertices[t[0]]);
    const double a2 = std::sqrt(dot3(cross3(e01, e02), cross3(e01, e02)));  // twice the area
    if (!(a2 > 0)) continue;
    for (int k = 0; k < 3; ++k) area[t[std::size_t(k)]] += a2 / 6;
    for (int k = 0; k < 3; ++k) {
      // The angle at corner k weighs the opposite edge (i, j).
      const std::uint32_t c = t[std::size_t(k)], i = t[std::size_t((k + 1) % 3)], j = t[std::size_t((k + 2) % 3)];
      const V3 a = sub(mesh.vertices[i], mesh.vertices[c]), b = sub(mesh.vertices[j], mesh.vertices[c]);
      const double cot = std::clamp(dot3(a, b) / a2, -1e3, 1e3);
      const V3 eij = sub(mesh.vertices[j], mesh.vertices[i]);
      for (int d = 0; d < 3; ++d) {
        lap[i][std::size_t(d)] += 0.5 * cot * eij[std::size_t(d)];
        lap[j][std::size_t(d)] -= 0.5 * cot * eij[std::size_t(d)];
      }
    }
  }
  std::vector<double> H(nv, 0.0);
  for (std::size_t v = 0; v < nv; ++v)
    if (area[v] > 0) H[v] = std::sqrt(dot3(lap[v], lap[v])) / (2 * area[v]);
  // 2. Scales.
  Vec3 lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const Vec3& p : mesh.vertices)
    for (int k = 0; k < 3; ++k) {
      lo[std::size_t(k)] = std::min(lo[std::size_t(k)], p[std::size_t(k)]);
      hi[std::size_t(k)] = std::max(hi[std::size_t(k)], p[std::size_t(k)]);
    }
  const double diag = std::sqrt(dot3(sub(hi, lo), sub(hi, lo)));
  if (!(diag > 0)) return Status(ErrorCode::invalid_argument, "saliency: the mesh has no extent");
  const double eps = 0.003 * diag;
  constexpr int kScales = 5;
  double sigma[2 * kScales];  // sigma_i, then 2 sigma_i
  for (int i = 0; i < kScales; ++i) {
    sigma[i] = (2 + i) * eps;
    sigma[kScales + i] = 2 * sigma[i];
  }
  const double reach = 2 * sigma[2 * kScales - 1];  // 2 x the widest
  // 3. Gaussian-weighted means over a grid of cell `reach`.
  auto cell_of = [&](const Vec3& p) {
    std::array<long long, 3> c;
    for (int k = 0; k < 3; ++k) c[std::size_t(k)] = (long long)std::floor((double(p[std::size_t(k)]) - lo[std::size_t(k)]) / reach);
    return c;
  };
  auto key = [](long long x, long long y, long long z) { return (x * 73856093LL) ^ (y * 19349663LL) ^ (z * 83492791LL); };
  std::unordered_map<long long, std::vector<std::uint32_t>> grid;
  for (std::uint32_t v = 0; v < nv; ++v) {
    const auto c = cell_of(mesh.vertices[v]);
    grid[key(c[0], c[1], c[2])].push_back(v);
  }
  std::vector<std::array<double, 2 * kScales>> G(nv);
  double inv2s2[2 * kScales], lim2[2 * kScales];
  for (int i = 0; i < 2 * kScales; ++i) {
    inv2s2[i] = 1 / (2 * sigma[i] * sigma[i]);
    lim2[i] = 4 * sigma[i] * sigma[i];
  }
  for (std::uint32_t v = 0; v < nv; ++v) {
    double num[2 * kScales] = {}, den[2 * kScales] = {};
    const auto c = cell_of(mesh.vertices[v]);
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == grid.end()) continue;
          for (std::uint32_t u : it->second) {
            const V3 d = sub(mesh.vertices[u], mesh.vertices[v]);
            const double r2 = dot3(d, d);
            if (r2 > lim2[2 * kScales - 1]) continue;
            for (int i = 0; i < 2 * kScales; ++i)
              if (r2 <= lim2[i]) {
                const double w = std::exp(-r2 * inv2s2[i]);
                num[i] += w * H[u];
                den[i] += w;
              }
          }
        }
    for (int i = 0; i < 2 * kScales; ++i) G[v][std::size_t(i)] = den[i] > 0 ? num[i] / den[i] : 0;
  }
  // 1-ring adjacency for local maxima.
  std::vector<std::vector<std::uint32_t>> ring(nv);
  for (const Triangle& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      ring[t[std::size_t(k)]].push_back(t[std::size_t((k + 1) % 3)]);
      ring[t[std::size_t(k)]].push_back(t[std::size_t((k + 2) % 3)]);
    }
  std::vector<float> out(nv, 0.0f);
  std::vector<double> S(nv);
  for (int i = 0; i < kScales; ++i) {
    double smin = 1e300, smax = -1e300;
    for (std::size_t v = 0; v < nv; ++v) {
      S[v] = std::abs(G[v][std::size_t(i)] - G[v][std::size_t(kScales) + std::size_t(i)]);
      smin = std::min(smin, S[v]);
      smax = std::max(smax, S[v]);
    }
    const double span = smax - smin;
    for (double& s : S) s = span > 0 ? (s - smin) / span : 0.0;
    // M = 1 after normalising (when span > 0); m = mean of the other local maxima.
    double sum = 0, M = 0;
    std::size_t count = 0, at_max = SIZE_MAX;
    for (std::size_t v = 0; v < nv; ++v)
      if (S[v] > M || at_max == SIZE_MAX) {
        M = S[v];
        at_max = v;
      }
    for (std::size_t v = 0; v < nv; ++v) {
      if (v == at_max || ring[v].empty()) continue;
      bool peak = true;
      for (std::uint32_t u : ring[v])
        if (S[u] > S[v]) {
          peak = false;
          break;
        }
      if (peak) {
        sum += S[v];
        ++count;
      }
    }
    const double m = count ? sum / double(count) : 0.0;
    const double gain = (M - m) * (M - m);
    for (std::size_t v = 0; v < nv; ++v) out[v] += float(S[v] * gain);
  }
  return out;
}

std::vector<double> saliency_at(const Mesh& mesh, std::span<const float> saliency, std::span<const Vec3> centres) {
  std::vector<double> out(centres.size(), std::nan(""));
  if (saliency.size() != mesh.vertices.size()) return out;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    double best = 1e300;
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      const V3 d = sub(mesh.vertices[v], centres[c]);
      const double r2 = dot3(d, d);
      if (r2 < best) {
        best = r2;
        out[c] = saliency[v];
      }
    }
  }
  return out;
}

}  // namespace distinct
