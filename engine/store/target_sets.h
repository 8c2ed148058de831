// Stored target sets (migrations/0008_target_sets.sql): what a prepared retrieval's targets
// need (their selected regions, descriptors, norms, match points and calibration), one row per
// target and selection, so a later prepare_retrieval reads them instead of selecting again
// (paper Sec. 5; docs/retrieval.md "Queries from the store"). Internal to store/.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "distinct/evaluation.h"
#include "distinct/retrieval.h"
#include "store/sqlite.h"
#include "store/tables.h"

namespace distinct::detail {

// A target set (migrations/0008_target_sets.sql): every target's selected regions (point
// indices in the order taken, their selection scores) and, for the scales the match uses,
// their descriptors as stored (before --sqrt), squared norms and match points.
struct TargetSet {
  std::vector<std::vector<std::uint32_t>> selected;
  std::vector<std::vector<double>> values;
  TargetPoints targets;  // start, points, desc (the matched scales; the others empty)
};

// Where a target set is kept and what it must have been made from.
struct TargetSetKey {
  std::int64_t ps = 0, classification = 0, run_id = 0;  // run_id 0: not by distinction
  std::string selection, corpus_sha256;
};

// Everything a target's selection depends on besides the targets and the run: the method,
// the scores it ranks by (K = 1: one scale's; else the mean or best over scales), the
// greedy selection's settings, and the seed (random, and the order of unscored regions).
std::string target_set_selection(const RetrievalQuery& o, const ParameterSetInfo& ps);

// The stored target set of `key` for targets `ids` (in order), or nothing when there is
// none, it was made from other targets or another run, or a row is malformed (derived data:
// selected afresh then). One pass, each blob copied once, straight into the matcher's arrays
// (reserved for `most` regions per target: no reallocation).
std::optional<TargetSet> read_target_set(const Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                                         std::size_t P, std::size_t dim, std::size_t most, const std::vector<std::size_t>& scales,
                                         bool calibrated);

// Replaces the target set of `key` in one transaction (keeping the newest few per parameter
// set and classification).
void write_target_set(Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                      const std::vector<std::size_t>& scales, const TargetSet& set);

}  // namespace distinct::detail
