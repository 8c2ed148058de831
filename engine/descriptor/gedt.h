// Gaussian Euclidean Distance Transform on a voxel grid (Kazhdan 2004; reference/hsd.md
// steps 2-4): rasterize triangles, exact squared EDT truncated at a few Gaussian widths,
// then exp(-d^2 / (2 sigma^2)).
#pragma once

#include <cstddef>
#include <vector>

#include "distinct/descriptor.h"
#include "distinct/mesh.h"

namespace distinct::detail {

// A scalar field on voxel centres origin + h * (i, j, k), stored x fastest.
struct VoxelGrid {
  double origin[3] = {0, 0, 0};  // world position of voxel (0, 0, 0)
  double h = 1;                  // voxel edge length, world units
  int n[3] = {0, 0, 0};          // voxels per axis
  std::vector<float> values;     // n[0] * n[1] * n[2]

  std::size_t index(int x, int y, int z) const { return (std::size_t(z) * n[1] + y) * n[0] + x; }
  std::size_t size() const { return std::size_t(n[0]) * n[1] * n[2]; }
  // Trilinear interpolation at the voxel coordinates c + r * (dx[k], dy[k], dz[k]) for
  // k < count, times `weight`, into out[k]. Coordinates are clamped into the grid, which is
  // exact for grids from build_gedt(): each face of such a grid lies either beyond the
  // truncation margin of the mesh (the field is 0 there) or beyond the reach of every region.
  void sample_shell(const float c[3], float r, const float* dx, const float* dy, const float* dz, int count,
                    float weight, float* out) const;
};

// Axis-aligned box in world coordinates.
struct Box {
  double lo[3];
  double hi[3];
};

// Builds the GEDT of `mesh` over `box` with voxel size `h`. Distances are exact up to
// `truncation` voxels; beyond, the field is 0. Fails with resource_limit if the grid would
// exceed `max_voxels`.
VoxelGrid build_gedt(const Mesh& mesh, const Box& box, double h, double sigma, int truncation,
                     std::size_t max_voxels, DescribeTimings* timings);

}  // namespace distinct::detail
