// The recompute of one distinction run (Database::recompute) as one object whose parts live
// in separate files (one job each):
//   recompute.cpp         run(): the order of the stages, what is fresh, the inputs
//   recompute_exact.cpp   exact profiles: stored rows read, missing pairs computed chunk by
//                         chunk, ranking
//   recompute_stream.cpp  an incremental chunk from descriptors streamed over reader connections
//   recompute_reuse.cpp   the incremental paths: a relabel re-ranks a few meshes' rows; an add
//                         or remove re-scores from the stored class-mate ranks
//   recompute_approx.cpp  approximate distinction: FLANN indexes and neighbour lists
//   recompute_write.cpp   the run written in place, and its vertex maps
// What the stages are and where their arithmetic lives: recompute.cpp's header. Internal.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>
#include <unordered_map>

#include "distinct/profile_runner.h"
#include "distinction/pair_cover.h"
#include "distinction/reuse_plan.h"
#include "store/ann_store.h"
#include "store/database_impl.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct::detail {

// A stored profile row's bytes beyond its floats (keys, hashes, the index and page overhead),
// as measured on SHREC07 and at 907 meshes (670-760 bytes a row of 128 floats).
inline constexpr double kProfileRowOverhead = 200;

// Descriptors per counted tile when RecomputeOptions::tile_meshes is 0.
inline constexpr std::size_t kTileRows = 16384;

class Recompute {
 public:
  // check (if given): the damage in the named tables' trees, the schema or the freelist
  // (detail::damage), on a connection of its own: the first check runs beside the run's
  // reads and ranking and is awaited before the first write.
  using Check = std::function<std::vector<std::string>(const std::vector<std::string>& tables)>;
  Recompute(detail::Connection& db, const RecomputeOptions& o, Check check) : db_(db), o_(o), check_(std::move(check)) {}

  Result<RecomputeReport> run();

 private:
  // Parameter set, classification, scales, the ranked meshes and their labels.
  void resolve();

  // The descriptors of one scale of every ranked mesh as a DescriptorSet over x_ (the time
  // into the report's descriptor_read_seconds), read once for calls in a row at one scale
  // (a removal's columns, then the counted rows or an add's pairs).
  DescriptorSet load_descriptors(std::size_t scale);
  // The distance kernel's options for this run.
  ProfileOptions kernel_options() const {
    ProfileOptions po;
    po.threads = o_.threads;
    return po;
  }

  // Brings the profiles of one scale up to date and scores them: the stored rows are read in
  // one pass (values and freshness) into the scale's matrix, the stale pairs are computed
  // chunk by chunk, stored and written into the matrix, and the matrix is ranked in memory.
  Status update_profiles(std::size_t scale);

  // Computes and stores the pairs of one scale that involve the meshes `d` (a cover of the
  // stale pairs; dirty[l] marks its members), writing them into `prof` too. The chunks are
  // computed by the options' ProfileRunner (this process unless distinct-mpi gives its own);
  // each is stored here, in chunk order, as the runner hands it back.
  // The incremental path hands each chunk's distances to `keep` (members, their rows `out`,
  // every other mesh's column of them `back`, laid out as ProfileRunner::cross gives them)
  // and stores the pairs from them; without `keep` they are written into `prof`.
  using Keep = std::function<void(const std::vector<std::size_t>& mem, std::span<const float> out, std::span<const float> back)>;
  Status compute_profiles(std::size_t scale, const std::vector<std::size_t>& d, const std::vector<char>& dirty,
                          std::vector<float>& prof, const Keep& keep = {});

  // After a relabel (the same meshes and sigma; the stored run complete, with the labels it
  // was ranked with): only regions of the classes a mesh left or joined can score otherwise.
  // Every measure depends only on where a region's own class lies in its ranked list, and the
  // list (every other labelled mesh, by distance) is the same while no mesh gained or lost a
  // label; so only those meshes' profile rows are read and ranked, and every other region
  // keeps its stored score. At 907 meshes that reads ~2% of the profiles instead of all.
  // False when this does not apply (or a row is not fresh): then every region is ranked.
  bool rerank_relabelled();

  // Ranks the regions of the meshes `rows` from their stored profile rows at one scale, into
  // scores[(mesh * points + p)], keeping their class-mate ranks. False when a row is missing
  // or stale.
  bool rank_rows(std::size_t scale, std::span<const std::size_t> rows, std::vector<double>& scores);

  // Without profiles (free_): ranks the regions of the meshes `rows` from their distances to
  // every mesh, counted tile by tile and dropped (distinct/profile_runner.h, MateKeys), into
  // scores[(mesh * points + p)], keeping their class-mate ranks.
  void count_rows(std::size_t scale, std::vector<std::size_t> rows, std::vector<double>& scores);

  // Keeps the class-mate ranks distinctions_with_ranks gave for the rows of `meshes` (points
  // rows each, in that order), to be stored with the run.
  void keep_ranks(std::size_t scale, std::span<const std::size_t> meshes, const std::vector<detail::RelevantRank>& mates,
                  const std::vector<std::size_t>& offsets);

  // Whether a ranked mesh is not among the stored run's (or there is no run): pairs will be
  // computed and stored.
  bool meshes_new_to_run();


  // After meshes were added or removed (every other mesh's content and label unchanged, the
  // stored run complete with its labels and class-mate ranks): a region's list changed only by
  // the meshes that joined or left it. A region whose class gained no member is re-scored from
  // its stored class-mate ranks and its distances to those meshes (detail::rescore): the pairs
  // just computed for an added mesh, the pairs a removed mesh left behind (removed_meshes) or,
  // without stored profiles, its distances computed from its kept descriptors
  // (removed_columns); the regions of the new meshes and of a class that gained one are ranked
  // from their profile rows. So an add or remove reads and ranks a few meshes' rows instead of
  // all. False when this does not apply (nothing is changed then): every region is ranked.
  bool rank_joined_left();
  // The columns cols[g] (every region's distance to removed mesh gone[g], for g in `which`)
  // from the removed meshes' kept descriptors, by the profile kernel. False when one's are
  // not kept (a mesh removed before schema version 19).
  bool removed_columns(std::size_t scale, const std::vector<RemovedMesh>& gone, const std::vector<std::size_t>& which,
                       std::vector<std::vector<float>>& cols);

  // The meshes' region id ranges (detail::mesh_id_ranges), found when first needed.
  const detail::MeshIdRanges& ranges();

  // One incremental chunk (the pairs of the meshes `mem` with every mesh, as
  // compute_cross_chunk gives them) from the scale's descriptors streamed in blocks of whole
  // meshes, instead of read whole into one array first: each of `threads` readers scans its
  // share of the meshes on a read-only connection of its own and computes each block as it
  // comes (compute_cross_block, the same values bit for bit), so the reads run on every core,
  // between the products, from blocks that stay in cache, and no array of a whole scale is
  // made (SHREC07: 104 MB per scale, whose first touch alone took 0.06-0.2 s). `read_seconds`:
  // the readers' mean time in the scans.
  void stream_chunk(std::size_t scale, const std::vector<std::size_t>& mem, std::vector<float>& out,
                    std::vector<float>& back, double& read_seconds);

  // The ranked meshes' regions, read when first needed.
  const detail::RegionTable& regions();

  // Fails if the check started in run() found damage (waits for it; once).
  void await_check();

  // Nothing to do: the stored run has the same inputs and method and all its scores (and
  // maps, when they are to be stored).
  // (`tables`: what to check before recording the labels of a run of an earlier schema.)
  bool run_is_fresh(const std::vector<std::string>& tables);

  // Approximate distinction: each scale's FLANN index is brought up to date and committed
  // on its own (a kill keeps the indexes already built), then searched. A FLANN k-means build
  // runs on one core, so the next scale's index is built on a second thread while this
  // scale's search runs (one build at a time: FLANN seeds its k-means from the process's one
  // rand() state, and two at once would make the indexes depend on timing). Only this
  // thread talks to SQLite.
  struct ScaleIndex {
    std::vector<float> x;  // the scale's descriptors
    detail::AnnSync sync;
    std::future<void> building;
  };

  // Reads scale si's descriptors and stored index; a needed build starts on its own thread.
  void open_scale_index(std::size_t si, ScaleIndex& out);

  Status approximate_scores(std::vector<std::vector<double>>& scores);

  // Brings scale si's neighbour lists up to date and scores them. A stored list stays valid
  // while its mesh's content and the index build are the same: a list holding a point removed
  // since is searched again, the others are merged with the points added since they were
  // searched (AnnIndex::merge: the result is what a new search gives, since removed points are
  // still visited by FLANN and points added since the build are searched exhaustively), and
  // the lists of new meshes are searched. So an incremental run equals a run of the same index
  // with no stored list (tested), and a relabel searches nothing. Lists that changed are stored.
  Status search_scale(std::size_t si, const ScaleIndex& in, std::vector<double>& out);

  // Scores every computed scale and writes the run in one transaction: only the scores that
  // changed, and (store_vertex_maps) the vertex maps of the meshes with a changed score (a
  // relabel changes the rankings of the classes it moves a mesh between, so it rewrites those,
  // not the database). Without store_vertex_maps every stored map of the run is dropped.
  Status write_run(std::vector<std::vector<double>>& scores);

  // Vertex maps of the meshes with a changed score, or missing a map of a computed scale.
  // Geometry is read here (one thread talks to SQLite); maps are computed on all threads.
  Status write_vertex_maps(std::int64_t run, const std::vector<std::vector<double>>& scores, std::vector<char>& changed);

  // The approximate search's effort: the options', or the index's default (AnnParams).
  int checks() const { return o_.checks > 0 ? o_.checks : o_.ann.default_checks(); }

  detail::Connection& db_;
  const RecomputeOptions& o_;
  Check check_;
  std::future<std::vector<std::string>> checked_;  // the first check, running beside the reads
  bool profiles_checked_ = false;
  bool free_ = false;               // exact without stored profiles (over RecomputeOptions::profile_budget)
  bool profiles_lost_ = false;      // a scale has no profile at all (a table made again, emptied): every pair is computed
  RecomputeReport report_;
  // Inputs.
  detail::ParameterSetInfo ps_;
  detail::ClassificationInfo cf_;
  std::vector<std::size_t> scale_idx_;   // the scales to compute
  detail::RankedMeshes meshes_;          // the ranked meshes, by id
  std::vector<int> labels_;              // dense class per mesh, -1 unclassified
  detail::RunKey key_;
  detail::RunInputs inputs_;
  std::vector<std::uint32_t> row_mesh_;  // mesh of each (mesh, point) row
  std::vector<std::vector<double>> exact_;  // per scale: exact scores, ranked with the profiles
  double early_score_seconds_ = 0;          // time spent computing exact_
  std::vector<std::vector<double>> old_;    // the stored run's scores, when already read
  detail::RunLeftovers leftovers_;          // ... and what it holds beyond the ranked meshes
  // Class-mate ranks computed now, per scale: mesh l's (points x class-mates) when have[l].
  // keys[l]: mesh l's class-mates (and so their distance keys) are not the stored ones.
  struct ScaleRanks {
    std::vector<char> have, keys;
    std::vector<std::vector<detail::RelevantRank>> mates;
  };
  std::vector<ScaleRanks> ranks_;
  bool ranks_complete_ = false;  // every region was ranked: the run's stored ranks are replaced
  // Working state.
  std::vector<float> x_;                 // descriptors of one scale
  std::size_t x_scale_ = SIZE_MAX;       // ... the scale x_ holds (none yet)
  // The profile matrix of one scale, (a * points + p) * m + b: one buffer for every scale (a
  // new 81 MB allocation per scale cost ~0.3 s of page faults on SHREC07).
  std::vector<float> matrix_;
  std::vector<float> rows_;  // some meshes' profile rows (rank_rows)
  detail::RegionTable regions_;
  // stream_chunk: the meshes' region id ranges (once), the readers' connections and blocks.
  std::optional<detail::MeshIdRanges> ranges_;
  std::vector<std::unique_ptr<detail::Connection>> readers_;
  std::vector<std::vector<float>> blocks_;
};

}  // namespace distinct::detail
