// The FLANN index of one scale of a parameter set, persisted in table ann_indexes
// (migrations/0004_ann_indexes.sql) and brought up to date with the ranked descriptors.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "distinct/ann.h"
#include "store/sqlite.h"
#include "store/tables.h"

namespace distinct::detail {

struct AnnSync {
  AnnIndex index;
  std::vector<std::int64_t> slots;  // region id per FLANN point, 0 where removed
  std::size_t added = 0, removed = 0;
  bool built = false;               // built from scratch now (or to be, when deferred)
  std::size_t built_points = 0;     // points of the tree
  std::string why_built;            // "no index", "parameters changed", "damaged: ...", "grew 2x", ...
  std::string sha256;               // of the stored tree (empty while a deferred build is pending)
};

// The stored tree of one scale, read and checked: FLANN version, dimension, slot list,
// checksum, and (when `params` is not empty) that it was built with `params`. False, with
// *why, when there is none or a check fails. The one reader of table ann_indexes: recompute
// (sync_ann_index) and the read API (Database::stored_ann_index) go through it.
struct StoredAnnTree {
  std::string params;               // AnnParams::describe() of the build
  std::vector<std::int64_t> slots;  // region id per FLANN point, 0 where removed
  std::size_t base = 0;             // points of the tree (the rest were added beside it)
  std::vector<std::uint8_t> tree;   // FLANN's saved index
  std::string sha256;
};
bool read_ann_tree(Connection& db, std::int64_t parameter_set, std::size_t scale, std::size_t dimension,
                   const std::string& params, StoredAnnTree& out, std::string& why);

// Loads the stored index (after checking its checksum, FLANN version, parameters and shape;
// any failure means a rebuild, never a crash), removes the points of regions no longer in
// `region_ids`, adds the new ones (searched exhaustively beside the tree), rebuilds from
// scratch when the points added since the build reach 1/8 of the tree's or half of the
// tree's points are gone, and stores the result if anything changed (inside the caller's
// transaction). `rows` holds the descriptors of `region_ids`, in that order.
//
// With `defer_build`, a needed build is left to the caller (`built` set, `index` empty,
// nothing stored): recompute builds several scales' indexes at once, one per thread (a FLANN
// k-means build runs on one core), then calls build_ann_index and store_ann_index for each.
AnnSync sync_ann_index(Connection& db, std::int64_t parameter_set, std::size_t scale, const AnnParams& params,
                       std::span<const float> rows, std::size_t dimension, std::span<const std::int64_t> region_ids,
                       bool defer_build = false);
// Builds a deferred index over `rows` (no database: safe on any thread). Throws on failure.
void build_ann_index(AnnSync& sync, std::span<const float> rows, std::size_t dimension, const AnnParams& params);
// Stores a built index (inside the caller's transaction) and sets sync.sha256.
void store_ann_index(Connection& db, std::int64_t parameter_set, std::size_t scale, const AnnParams& params,
                     std::size_t dimension, AnnSync& sync);

// Stored neighbour lists of one scale and search setting (migrations/0011): per ranked mesh,
// whether it has lists and what they were searched against; `ids` (ranked meshes x points x
// k, SIZE_MAX past a short list) holds them. Lists of meshes no longer ranked are deleted.
struct NeighborListStamp {
  bool present = false;
  std::string content_hash, index_sha256;
  std::size_t index_points = 0;
};
std::vector<NeighborListStamp> read_neighbor_lists(Connection& db, std::int64_t parameter_set, std::size_t scale,
                                                   const std::string& search, const RankedMeshes& meshes, std::size_t points,
                                                   std::size_t k, std::vector<std::size_t>& ids);
// Stores the lists of ranked mesh `l` (its points x k ids) with its stamp.
void write_neighbor_lists(Connection& db, std::int64_t parameter_set, std::size_t scale, const std::string& search,
                          const RankedMesh& mesh, const std::string& index_sha256, std::size_t index_points,
                          std::span<const std::size_t> ids);
// Drops every list of this scale searched in another index build than `index_sha256`.
void drop_neighbor_lists_of_other_builds(Connection& db, std::int64_t parameter_set, std::size_t scale,
                                         const std::string& index_sha256);

}  // namespace distinct::detail
