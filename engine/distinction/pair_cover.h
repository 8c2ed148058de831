// Scheduling an incremental profile update (docs/distinction.md "Distinction", step 1): which meshes'
// profiles to recompute so that every missing (mesh, mesh) pair is covered. Internal.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace distinct::detail {

// `fresh[a * m + b]` is nonzero when the stored profile of pair (a, b) is fresh. Returns a small
// set of meshes (ascending) such that every pair a != b with a missing direction has a or b
// in it, by greedy vertex cover (repeatedly the mesh touching most uncovered pairs): adding
// k meshes to m selects those k, so the update costs k x m pairs, not m x m. `dirty[l]` is
// set to 1 for the selected meshes, 0 otherwise. REQUIRES: fresh.size() == m * m.
std::vector<std::size_t> pair_cover(std::span<const char> fresh, std::size_t m, std::vector<char>& dirty);

}  // namespace distinct::detail
