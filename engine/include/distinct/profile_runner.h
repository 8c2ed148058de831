// Who computes the distance-profile chunks of a recompute (paper Sec. 3.3; docs/mpi.md "Recompute
// over MPI"). `Database::recompute` plans the exact profiles of each scale as chunks and hands
// them to a ProfileRunner: this base class computes them here, on `ProfileOptions::threads`;
// `distinct-mpi` (cli/mpi/) gives its own runner that spreads the chunks over MPI ranks. The
// database stays with the caller's process: a runner only computes, and the recompute writes
// each chunk's rows to SQLite as the runner hands them back, in chunk order.
//
// Results do not depend on the runner: every chunk is one call of the kernel below with the
// same options (the chunk's own blocks, whatever rank or thread count computes it), and the
// kernel's values do not depend on its thread count. A runner must call `ready` for chunk c
// only after chunks 0..c are complete, on the thread that called it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "distinct/ann.h"
#include "distinct/distinction.h"
#include "distinct/status.h"

namespace distinct {

// Chunk c of a from-scratch scale of m meshes: meshes [c * chunk, min(m, (c + 1) * chunk)).
struct SymmetricChunk {
  std::size_t begin = 0, end = 0;
};
std::vector<SymmetricChunk> symmetric_chunks(std::size_t meshes, std::size_t chunk);

// Computes chunk `c` of self_distance_profiles(set) into `prof` (set.rows() x set.meshes()):
// the rows of meshes [begin, end) at every mesh >= begin, and the rows of meshes >= end at
// the meshes [begin, end). Nothing else of `prof` is touched.
Status compute_symmetric_chunk(const DescriptorSet& set, SymmetricChunk c, const ProfileOptions& options,
                               std::span<float> prof);

// The rows of meshes `meshes` (indices into `set`, any order) gathered into `rows`, mesh after
// mesh, as a set of their own (its data points into `rows`). Errors: invalid_argument on a
// mesh outside the set.
Result<DescriptorSet> gather_meshes(const DescriptorSet& set, std::span<const std::size_t> meshes, std::vector<float>& rows);

// Computes one incremental chunk: the pairs of the meshes `members` (indices into `set`) with
// every mesh of `set`. out: members' rows x set.meshes(); back: set.rows() x members.size()
// (cross_distance_profiles of the members against the set). Both are resized.
Status compute_cross_chunk(const DescriptorSet& set, std::span<const std::size_t> members,
                           const ProfileOptions& options, std::vector<float>& out, std::vector<float>& back);

// One block of whole meshes of a set against an incremental chunk's members: writes the
// entries of compute_cross_chunk's `out` and `back` that belong to the block's meshes, with
// the same values (each is the smallest direct distance among a mesh's candidates, however
// the rows are blocked). `queries`: the members' rows, mesh after mesh, as compute_cross_chunk
// gathers them; `block`: the block's rows, its mesh j being mesh meshes[j] of the set, whose
// mesh offsets are `offsets`; out: queries.rows() x set meshes; back: set rows x member
// meshes. So a chunk can be computed from blocks streamed from storage, without holding the
// whole set (Database::recompute does so when one chunk covers an incremental run).
Status compute_cross_block(const DescriptorSet& queries, const DescriptorSet& block, std::span<const std::size_t> meshes,
                           std::span<const std::size_t> offsets, const ProfileOptions& options, std::span<float> out,
                           std::span<float> back);

// Exact distinction without stored profiles (docs/scale.md "Exact without profiles"): every
// measure depends only on where a region's class-mates lie in its ranked list (Sec. 3.3), so
// a region needs, beside its class-mates' distances, only how many other labelled meshes rank
// ahead of each. Those counts add up over blocks of target meshes, so each block's distances
// are counted and dropped: nothing of size meshes x meshes is held or stored.
//
// The ranked rows and their class-mates (pass 1, class by class: cheap beside the counts):
// ranked mesh k is mesh `meshes[k]` of the set; its rows' class-mates (the labelled members of
// its class but itself) are `keys[offsets[r], offsets[r + 1])` for ranked row r (rows of
// ranked mesh after ranked mesh), as rank keys (detail::rank_key: distance bits above the mesh
// index) in ascending order. Rows of an unlabelled mesh, or of a class of one, have none.
struct MateKeys {
  std::vector<std::size_t> meshes;   // ranked meshes, ascending indices into the set
  std::vector<std::size_t> offsets;  // ranked rows + 1
  std::vector<std::uint64_t> keys;
};
//
// The pass can be split into `shares` (MPI ranks): share `share` computes the keys of the
// classes balance_owners gives it (in class order, by ranked rows x member rows) and leaves
// the others' keys 0, so the shares' keys summed entry by entry are the whole pass's.
Status mate_keys(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> meshes,
                 const ProfileOptions& options, MateKeys& out, int share = 0, int shares = 1);

// Items of work `work` dealt to `shares` owners: in item order, each to the owner with the
// least work so far (ties: the lowest). Every process derives the same owners from the same work.
std::vector<int> balance_owners(const std::vector<std::uint64_t>& work, int shares);

// One unit of counting work: the ranked meshes at positions [q_begin, q_end) of MateKeys::meshes
// against the set's meshes [t_begin, t_end); with `both` (from scratch, every mesh ranked, so
// a ranked position is the mesh index) the target meshes' rows are counted against the query
// meshes too, from the same distances.
struct CountTile {
  std::size_t q_begin = 0, q_end = 0, t_begin = 0, t_end = 0;
  bool both = false;
};
// The tiles that count every ranked row against every mesh once: from scratch (every mesh
// ranked) tiles of `tile_meshes` meshes, each pair of them once (half the kernel work);
// otherwise the ranked meshes in tiles against every tile of the set.
std::vector<CountTile> count_tiles(std::size_t set_meshes, const MateKeys& mates, std::size_t tile_meshes);

// Adds tile `t`'s counts into `counts` (one per class-mate entry, as mates.keys): for ranked
// row r and its j-th class-mate, the labelled meshes of the tile (not r's mesh, not of its
// class) whose key is below class-mate j's and above class-mate j-1's.
Status count_tile(const DescriptorSet& set, std::span<const int> labels, const MateKeys& mates, const CountTile& t,
                  const ProfileOptions& options, std::span<std::uint32_t> counts);

// The scores of the ranked rows from their counts (every tile added): each row's measure as
// distinctions() gives it from the full profile, bit for bit, NaN for a row without
// class-mates; `ranks` / `offsets` as distinctions_with_ranks gives them (class-mates in mesh
// order, their distance bits and ranks).
struct CountedScores {
  std::vector<double> scores;           // per ranked row
  std::vector<std::uint32_t> mate_key;  // per class-mate entry, in mesh order: distance bits
  std::vector<std::uint32_t> mate_rank; // ... and rank
};
Result<CountedScores> counted_scores(std::span<const int> labels, const MateKeys& mates, std::span<const std::uint32_t> counts,
                                     Measure measure);

class ProfileRunner {
 public:
  virtual ~ProfileRunner() = default;

  // From scratch: every chunk of `chunks` into `prof` (set.rows() x set.meshes(), as
  // compute_symmetric_chunk); ready(c) once chunks 0..c are all in `prof`. A chunk's ready may
  // hand its rows to another thread to store: the runner writes later chunks only into rows
  // of later meshes. An error from `ready` ends the run and is returned.
  virtual Status symmetric(const DescriptorSet& set, const std::vector<SymmetricChunk>& chunks,
                           const ProfileOptions& options, std::span<float> prof,
                           const std::function<Status(std::size_t chunk)>& ready);

  // Incremental: chunk c = compute_cross_chunk(set, members[c]); ready(c, out, back) in
  // chunk order (the spans live until ready returns).
  virtual Status cross(const DescriptorSet& set, const std::vector<std::vector<std::size_t>>& members,
                       const ProfileOptions& options,
                       const std::function<Status(std::size_t chunk, std::span<const float> out,
                                                  std::span<const float> back)>& ready);

  // Without profiles: the class-mate keys of the ranked meshes `ranked` (mate_keys) into
  // `mates`, and the counts of every tile of count_tiles(set.meshes(), mates, tile_meshes)
  // into `counts` (resized to mates.keys.size()); progress(done, total) in tiles. Neither the
  // keys nor the sums depend on the order or the process that computes a class or a tile.
  virtual Status counted(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> ranked,
                         std::size_t tile_meshes, const ProfileOptions& options, MateKeys& mates,
                         std::vector<std::uint32_t>& counts, const std::function<void(std::size_t, std::size_t)>& progress);

  // Approximate (`recompute --approx`): for each i, the k nearest points of `index` to query
  // row `which[i]` of `rows` (rows of index.dimension() floats), as index.knn(query, k,
  // checks, ..., threads) gives them, into ids[i * k, (i + 1) * k); progress(done, total) in
  // blocks of kSearchBlock queries. A query's list does not depend on what else is searched,
  // nor where: a runner may split the queries over processes.
  static constexpr std::size_t kSearchBlock = 8192;
  virtual Status search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which,
                        std::size_t k, int checks, unsigned threads, std::span<std::size_t> ids,
                        const std::function<void(std::size_t, std::size_t)>& progress);

 protected:
  // search()'s arguments checked (invalid_argument): rows of the index's dimension, every
  // `which` a row, k ids per query. A runner checks before it hands any of them on.
  static Status check_search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which,
                             std::size_t k, std::span<const std::size_t> ids);
};

}  // namespace distinct
