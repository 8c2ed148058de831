// Random surface points with normals: the centres of the spherical regions (paper Sec. 3.1).
#pragma once

#include <cstdint>
#include <vector>

#include "distinct/mesh.h"

namespace distinct {

struct SurfacePoint {
  Vec3 position;             // on the surface
  Vec3 normal;               // unit normal of the triangle it lies on (soups: sign arbitrary)
  std::uint32_t triangle;    // index of that triangle in the mesh
};

struct SamplingOptions {
  std::uint32_t count = 128;  // points per mesh (paper: 128)
  std::uint64_t seed = 1;     // same mesh + same seed -> same points, on every platform
};

// Stratified area-proportional sampling in O(triangles + count): the unit interval of
// cumulative area is cut into `count` equal strata, one uniform point per stratum picks the
// triangle, then a uniform point inside it. Each triangle receives floor or ceil of its
// expected share count*area/total (give or take one per stratum boundary).
// REQUIRES: mesh has at least one triangle of nonzero area.
std::vector<SurfacePoint> sample_surface(const Mesh& mesh, const SamplingOptions& options = {});

}  // namespace distinct
