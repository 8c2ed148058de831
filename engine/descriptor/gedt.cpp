// Gaussian Euclidean Distance Transform (Kazhdan 2004, as reference/hsd.md steps 2-4):
//  1. Rasterize: each triangle is swept in steps of at most 2/3 voxel and the voxel nearest
//     each sample is marked (as the reference code). Triangles much larger than the grid are
//     split recursively and parts outside the grid dropped, so cost is bounded by the grid.
//  2. Squared EDT, separable (Saito & Toriwaki 1994): a 1D distance pass along x, then
//     min over |k| <= K of f(. + k) + k^2 along y and z. Restricting k to the truncation K
//     keeps the result exact wherever the true distance is <= K voxels, and the y/z passes
//     become dense vector min/add loops over x.
//  3. GEDT = exp(-d^2 / (2 sigma^2)), 0 where d > K (exp(-K^2/16) = 1.2e-4 for the defaults).
#include "descriptor/gedt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "util/clock.h"
#include "util/failure.h"

namespace distinct::detail {
namespace {


struct P3 {
  double x, y, z;
};
P3 lerp(const P3& a, const P3& b, double t) { return {a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t}; }
double dist(const P3& a, const P3& b) { return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z)); }

class Rasterizer {
 public:
  Rasterizer(std::vector<std::uint8_t>& mark, const int n[3]) : mark_(mark), n_{n[0], n[1], n[2]} {}

  void triangle(const P3& a, const P3& b, const P3& c) {
    const double lo[3] = {std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}), std::min({a.z, b.z, c.z})};
    const double hi[3] = {std::max({a.x, b.x, c.x}), std::max({a.y, b.y, c.y}), std::max({a.z, b.z, c.z})};
    for (int k = 0; k < 3; ++k)
      if (hi[k] < -1 || lo[k] > n_[k]) return;  // entirely outside the grid
    const double edge = std::max({dist(a, b), dist(b, c), dist(c, a)});
    if (edge > 48) {  // split into four and recurse, so off-grid parts are dropped early
      const P3 ab = lerp(a, b, 0.5), bc = lerp(b, c, 0.5), ca = lerp(c, a, 0.5);
      triangle(a, ab, ca);
      triangle(ab, b, bc);
      triangle(ca, bc, c);
      triangle(ab, bc, ca);
      return;
    }
    const int steps = std::max(1, static_cast<int>(std::ceil(edge * 1.5)));  // spacing <= 2/3 voxel
    const double inv = 1.0 / steps;
    for (int i = 0; i <= steps; ++i) {
      for (int j = 0; i + j <= steps; ++j) {
        const double u = i * inv, v = j * inv;
        mark(a.x + (b.x - a.x) * u + (c.x - a.x) * v, a.y + (b.y - a.y) * u + (c.y - a.y) * v,
             a.z + (b.z - a.z) * u + (c.z - a.z) * v);
      }
    }
  }

 private:
  void mark(double x, double y, double z) {
    const long ix = std::lround(x), iy = std::lround(y), iz = std::lround(z);
    if (ix < 0 || iy < 0 || iz < 0 || ix >= n_[0] || iy >= n_[1] || iz >= n_[2]) return;
    mark_[(std::size_t(iz) * n_[1] + iy) * n_[0] + ix] = 1;
  }
  std::vector<std::uint8_t>& mark_;
  int n_[3];
};

// Squared EDT of the marked voxels, each squared distance capped at cap = (K+1)^2.
void truncated_edt(const std::vector<std::uint8_t>& mark, const int n[3], int K, std::vector<std::uint16_t>& d2,
                   std::vector<std::uint16_t>& tmp) {
  const int nx = n[0], ny = n[1], nz = n[2];
  const std::uint16_t cap = static_cast<std::uint16_t>((K + 1) * (K + 1));
  const std::size_t slice = std::size_t(nx) * ny;
  // Pass 1, along x: 1D distance to the nearest mark, capped at K+1, squared.
  for (std::size_t row = 0; row < std::size_t(ny) * nz; ++row) {
    const std::uint8_t* m = mark.data() + row * nx;
    std::uint16_t* out = tmp.data() + row * nx;
    int d = K + 1;
    for (int x = 0; x < nx; ++x) {
      d = m[x] ? 0 : std::min(d + 1, K + 1);
      out[x] = static_cast<std::uint16_t>(d);
    }
    d = K + 1;
    for (int x = nx - 1; x >= 0; --x) {
      d = m[x] ? 0 : std::min(d + 1, K + 1);
      const int best = std::min<int>(d, out[x]);
      out[x] = static_cast<std::uint16_t>(best * best);
    }
  }
  // Pass 2, along y: d2[y] = min_k tmp[y + k] + k^2.
  for (int z = 0; z < nz; ++z) {
    const std::uint16_t* in = tmp.data() + z * slice;
    std::uint16_t* out = d2.data() + z * slice;
    for (int y = 0; y < ny; ++y) {
      std::uint16_t* o = out + std::size_t(y) * nx;
      std::fill(o, o + nx, cap);
      const int k0 = std::max(-K, -y), k1 = std::min(K, ny - 1 - y);
      for (int k = k0; k <= k1; ++k) {
        const std::uint16_t* r = in + std::size_t(y + k) * nx;
        const std::uint16_t kk = static_cast<std::uint16_t>(k * k);
        for (int x = 0; x < nx; ++x) o[x] = std::min<std::uint16_t>(o[x], static_cast<std::uint16_t>(r[x] + kk));
      }
    }
  }
  // Pass 3, along z: tmp[z] = min_k d2[z + k] + k^2 (row by row, vectorized over x).
  for (int z = 0; z < nz; ++z) {
    const int k0 = std::max(-K, -z), k1 = std::min(K, nz - 1 - z);
    for (int y = 0; y < ny; ++y) {
      std::uint16_t* o = tmp.data() + z * slice + std::size_t(y) * nx;
      std::fill(o, o + nx, cap);
      for (int k = k0; k <= k1; ++k) {
        const std::uint16_t* r = d2.data() + (z + k) * slice + std::size_t(y) * nx;
        const std::uint16_t kk = static_cast<std::uint16_t>(k * k);
        for (int x = 0; x < nx; ++x) o[x] = std::min<std::uint16_t>(o[x], static_cast<std::uint16_t>(r[x] + kk));
      }
    }
  }
  d2.swap(tmp);
}

}  // namespace

void VoxelGrid::sample_shell(const float c[3], float r, const float* __restrict dx, const float* __restrict dy,
                             const float* __restrict dz, int count, float weight, float* __restrict out) const {
  // Branch-free so that the loop vectorizes (gathers); the grid has at least 2 voxels per axis.
  const float hi[3] = {float(n[0]) - 1.0001f, float(n[1]) - 1.0001f, float(n[2]) - 1.0001f};
  const int sy = n[0], sz = n[0] * n[1];
  const float* __restrict v = values.data();
  for (int k = 0; k < count; ++k) {
    const float x = std::min(std::max(c[0] + r * dx[k], 0.0f), hi[0]);
    const float y = std::min(std::max(c[1] + r * dy[k], 0.0f), hi[1]);
    const float z = std::min(std::max(c[2] + r * dz[k], 0.0f), hi[2]);
    const int ix = int(x), iy = int(y), iz = int(z);  // floor: coordinates are >= 0
    const float tx = x - float(ix), ty = y - float(iy), tz = z - float(iz);
    const int i = ix + iy * sy + iz * sz;
    const float c00 = v[i] + tx * (v[i + 1] - v[i]);
    const float c10 = v[i + sy] + tx * (v[i + sy + 1] - v[i + sy]);
    const float c01 = v[i + sz] + tx * (v[i + sz + 1] - v[i + sz]);
    const float c11 = v[i + sz + sy] + tx * (v[i + sz + sy + 1] - v[i + sz + sy]);
    const float c0 = c00 + ty * (c10 - c00);
    const float c1 = c01 + ty * (c11 - c01);
    out[k] = weight * (c0 + tz * (c1 - c0));
  }
}

VoxelGrid build_gedt(const Mesh& mesh, const Box& box, double h, double sigma, int truncation,
                     std::size_t max_voxels, DescribeTimings* timings) {
  auto t0 = Clock::now();
  VoxelGrid grid;
  grid.h = h;
  std::size_t total = 1;
  for (int k = 0; k < 3; ++k) {
    grid.origin[k] = box.lo[k];
    const double cells = std::ceil((box.hi[k] - box.lo[k]) / h) + 2;  // >= 2: trilinear needs a neighbour
    if (!(cells >= 2) || cells > 1e5) fail(ErrorCode::resource_limit, "voxel grid extent out of range");
    grid.n[k] = static_cast<int>(cells);
    total *= std::size_t(grid.n[k]);
  }
  if (total > max_voxels)
    fail(ErrorCode::resource_limit, "voxel grid of " + std::to_string(grid.n[0]) + "x" + std::to_string(grid.n[1]) + "x" +
                                        std::to_string(grid.n[2]) + " exceeds the limit of " + std::to_string(max_voxels) +
                                        " voxels");

  std::vector<std::uint8_t> mark(total, 0);
  Rasterizer raster(mark, grid.n);
  const double inv_h = 1.0 / h;
  auto to_grid = [&](const Vec3& p) {
    return P3{(p[0] - grid.origin[0]) * inv_h, (p[1] - grid.origin[1]) * inv_h, (p[2] - grid.origin[2]) * inv_h};
  };
  for (const Triangle& t : mesh.triangles)
    raster.triangle(to_grid(mesh.vertices[t[0]]), to_grid(mesh.vertices[t[1]]), to_grid(mesh.vertices[t[2]]));
  auto t1 = Clock::now();

  std::vector<std::uint16_t> d2(total), tmp(total);
  truncated_edt(mark, grid.n, truncation, d2, tmp);
  const int cap = (truncation + 1) * (truncation + 1);
  std::vector<float> table(cap + 1, 0.0f);
  for (int d = 0; d < cap; ++d) table[d] = static_cast<float>(std::exp(-d / (2 * sigma * sigma)));
  grid.values.resize(total);
  for (std::size_t i = 0; i < total; ++i) grid.values[i] = table[d2[i]];
  if (timings) {
    timings->rasterize += std::chrono::duration<double>(t1 - t0).count();
    timings->distance_transform += seconds_since(t1);
  }
  return grid;
}

}  // namespace distinct::detail
