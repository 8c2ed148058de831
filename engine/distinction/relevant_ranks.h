// A region's own class in its ranked list (paper Sec. 3.3: every measure depends only on the
// places of the region's class-mates in the list of all other labelled meshes), kept per run
// (store: run_ranks) so that meshes joining or leaving the list re-score a region from their
// distances to it alone, without its whole profile (docs/distinction.md "Incremental
// recompute"). Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "distinct/distinction.h"
#include "distinct/metrics.h"
#include "distinction/strict.h"

namespace distinct::detail {

// One labelled class-mate of a region: its distance as ranked (the distance bits of
// rank_key: a non-negative float's bits, -0 and negatives as 0) and its place in the region's
// list (0-based: labelled meshes other than the region's own that rank ahead of it; ties by
// mesh, i.e. by id).
struct RelevantRank {
  std::uint32_t key = 0;
  std::uint32_t rank = 0;
};

// The statistic of a scored list that is the distinction.
double measure_value(const RetrievalScores& s, Measure measure);

// A distance as ranked: rank_key's distance bits.
inline std::uint32_t distance_key(float d) { return std::uint32_t(rank_key(d, 0) >> 32); }

// distinctions() that also gives each row's class-mates, in mesh order: row i's are
// ranks[offsets[i], offsets[i + 1]) (none for a row that cannot be ranked). Same scores.
Result<std::vector<double>> distinctions_with_ranks(std::span<const float> profiles, std::size_t meshes,
                                                    std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                    Measure measure, unsigned threads, std::vector<RelevantRank>& ranks,
                                                    std::vector<std::size_t>& offsets);

// A mesh that joins or leaves a region's list: its id and its distance bits to the region.
struct ListChange {
  std::int64_t id = 0;
  std::uint32_t key = 0;
};

// Re-scores a region whose list lost the meshes `leaving` (labelled before; class-mates among
// them are dropped from `mates`) and gained the meshes `joining` (labelled now, none a
// class-mate: a region whose class gains a member is ranked from its profile instead).
// `mates` / `mate_ids`: the region's class-mates as stored, in id order; rewritten to the new
// ones. `list_size`: the labelled meshes other than the region's own, now. Returns the
// measure of the new list (NaN when no class-mate is left), exactly as distinctions() scores it.
double rescore(std::vector<RelevantRank>& mates, std::vector<std::int64_t>& mate_ids, std::span<const ListChange> leaving,
               std::span<const ListChange> joining, std::size_t list_size, Measure measure);

}  // namespace distinct::detail
