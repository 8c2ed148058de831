// Random surface points with normals: the centres of the spherical regions (paper Sec. 3.1).
#pragma once

#include <cstdint>
#include <vector>

#include "distinct/mesh.h"
#include "distinct/status.h"

namespace distinct {

struct SurfacePoint {
  Vec3 position;             // on the surface
  Vec3 normal;               // unit normal of the triangle it lies on (soups: sign arbitrary)
  std::uint32_t triangle;    // index of that triangle in the mesh
};

// The most region centres per mesh any command or call accepts (128 times the paper's 128):
// 16,384 centres x 4 scales are 128 MiB of descriptors per mesh, and describing them takes
// about 50 s on two cores (measured on a 1,700-triangle mesh: 48.5 s, 211 MB peak).
inline constexpr std::uint32_t kMaxRegionPoints = 16384;

struct SamplingOptions {
  std::uint32_t count = 128;  // points per mesh (paper: 128), 1 .. kMaxRegionPoints
  std::uint64_t seed = 1;     // same mesh + same seed -> same points, on every platform
};

// Stratified area-proportional sampling in O(triangles + count): the unit interval of
// cumulative area is cut into `count` equal strata, one uniform point per stratum picks the
// triangle, then a uniform point inside it. Each triangle receives floor or ceil of its
// expected share count*area/total (give or take one per stratum boundary).
// Errors: invalid_argument when check_mesh(mesh) fails or count is 0 or above kMaxRegionPoints.
Result<std::vector<SurfacePoint>> sample_surface(const Mesh& mesh, const SamplingOptions& options = {});

}  // namespace distinct
