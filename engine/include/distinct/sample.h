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

// The most region centres per mesh any command or call accepts: 65,536 centres x 4 scales
// is 512 MiB of descriptors and about 30 minutes of describing on one core.
inline constexpr std::uint32_t kMaxRegionPoints = 65536;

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
