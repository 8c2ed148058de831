// Typed reads and writes of the store's tables (schema: migrations/, sql/README.md), shared
// by recompute and the public read API (read.cpp). Everything here moves arrays in and out
// of SQLite and nothing else: no distinction arithmetic. The SQL is in sql/statements.sql.
// Internal; failures throw detail::Failure (caught at the API boundary).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "distinct/distinction.h"
#include "distinct/mesh.h"
#include "distinction/relevant_ranks.h"
#include "store/sqlite.h"

namespace distinct::detail {

struct ParameterSetInfo {
  std::int64_t id = 0;
  std::size_t points = 0, dimension = 0;
  std::vector<double> scales;
};

// The parameter set `requested`, or with 0 the only one. Errors: not_found (none, or no such
// id), invalid_argument (0 with several).
ParameterSetInfo resolve_parameter_set(const Connection& db, std::int64_t requested);
// The index of `scale` among the set's scales (within 1e-9). Errors: invalid_argument.
std::size_t scale_index(const ParameterSetInfo& ps, double scale);

struct ClassificationInfo {
  std::int64_t id = 0, version = 0;
  std::string name;
};
// The classification `name`, or with "" the only one. Errors: not_found, invalid_argument.
ClassificationInfo resolve_classification(const Connection& db, const std::string& name);

// A mesh with fresh descriptors for a parameter set: the database a recompute ranks.
struct RankedMesh {
  std::int64_t id = 0;
  std::string hash;
  double radius_max = 0;
};

// The meshes whose descriptors for `ps` match their content, by id, and a dense position for
// each id.
struct RankedMeshes {
  std::vector<RankedMesh> meshes;
  std::unordered_map<std::int64_t, std::size_t> position;  // mesh id -> index in meshes
  std::size_t size() const { return meshes.size(); }
  // Position of `id`, or SIZE_MAX when it is not ranked.
  std::size_t find(std::int64_t id) const {
    auto it = position.find(id);
    return it == position.end() ? SIZE_MAX : it->second;
  }
  // 'id:hash,...' by id: what distinction_runs.meshes_fingerprint records (and the
  // distinction_status view recomputes in SQL).
  std::string fingerprint() const;
};
RankedMeshes ranked_meshes(const Connection& db, std::int64_t ps);

// The class id per ranked mesh in classification `cf` (-1: unclassified): what a run records
// as its labels.
std::vector<std::int64_t> class_ids(const Connection& db, std::int64_t cf, const RankedMeshes& meshes);
// Dense labels of those ids (0, 1, ... in order of first appearance; -1 stays -1), as
// distinctions() takes them.
std::vector<int> dense_labels(std::span<const std::int64_t> ids);

// Regions of the ranked meshes in (mesh, point) order.
struct RegionTable {
  std::vector<std::int64_t> ids;
  std::vector<Vec3> centres, normals;
  std::unordered_map<std::int64_t, std::size_t> row_of;  // region id -> row
};
RegionTable read_regions(const Connection& db, const ParameterSetInfo& ps, const RankedMeshes& meshes);

// The ranked meshes (rows l * points + p of `regions`) by their region ids, when each mesh's
// ids form a range that no other mesh's id falls in (what ingest writes: a mesh's regions in
// one transaction); empty `order` otherwise.
struct MeshIdRanges {
  std::vector<std::size_t> order;         // mesh indices, by their first region id
  std::vector<std::int64_t> first, last;  // the range of order[i]
};
MeshIdRanges mesh_id_ranges(const RegionTable& regions, std::size_t points);

// Streams one scale's descriptors of the meshes order[begin, end) of `ranges`, in blocks of
// whole meshes (at most `block_rows` rows, or one mesh), each mesh's rows in point order:
// block(first, last, rows) with the block holding order[first, last), its rows in `buffer`.
// One range scan of the table (scale_descriptors_between). Errors: corruption as
// read_scale_descriptors.
void stream_scale_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RegionTable& regions,
                              const MeshIdRanges& ranges, std::size_t begin, std::size_t end, std::size_t block_rows,
                              std::vector<float>& buffer,
                              const std::function<void(std::size_t first, std::size_t last, std::span<const float> rows)>& block);

// The descriptors of one scale of the regions `regions` (read_regions of the ranked meshes),
// in its row order, (mesh, point): out is meshes x points x dimension. Errors: corruption when
// a region lacks a descriptor or a blob has the wrong size.
void read_scale_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RegionTable& regions,
                            std::vector<float>& out);

// The stored geometry of a mesh (vertices only unless `with_triangles`). Errors: not_found.
Mesh read_geometry(const Connection& db, std::int64_t mesh_id, bool with_triangles);

// Profiles (per ordered pair of meshes and scale; float32 per point of the query mesh). A row
// records the first kProfileHashDigits hex digits of both meshes' content hashes (migration
// 0006).
inline constexpr std::size_t kProfileHashDigits = 16;
// What a profile row records of a mesh's content hash.
inline std::string_view profile_hash(std::string_view content_hash) { return content_hash.substr(0, kProfileHashDigits); }
// All stored profiles of one scale into out[(a * points + p) * m + b] (m = ranked meshes),
// and in the same pass which are fresh: fresh[a * m + b] = 1 where the stored pair (a, b) was
// computed from both current contents (stale ones are read too: the caller overwrites them).
void read_profiles(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                   std::vector<float>& out, std::vector<char>& fresh);
// The stored rows of the meshes `rows` only: out is rows.size() x points x m, as
// read_profiles lays out a mesh's rows (own-mesh column 0). False when a pair (a, b != a) of
// them is missing or not fresh.
bool read_profile_rows(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                       std::span<const std::size_t> rows, std::vector<float>& out);

class ProfileWriter {
 public:
  ProfileWriter(const Connection& db, std::int64_t ps, std::size_t scale, const RankedMeshes& meshes);
  // Stores pair (a, b): `points` floats at rows[p * stride] for p in [0, points).
  void put(std::size_t a, std::size_t b, const float* rows, std::size_t stride, std::size_t points);
  // Replaces every stored pair (a, *) by the pairs (a, b), b != a, in b order (the primary
  // key's: rows append): block is a's points x m profile matrix, block[p * m + b].
  void put_mesh(std::size_t a, const float* block, std::size_t points);
  std::size_t written() const { return written_; }

 private:
  void insert(std::size_t a, std::size_t b, const float* distances, std::size_t points);

  Statement insert_, delete_, delete_mesh_;
  std::int64_t ps_;
  std::size_t scale_;
  const RankedMeshes& meshes_;
  std::vector<float> column_, rows_;
  std::size_t written_ = 0;
};

// Distinction runs: one per (parameter set, classification, measure, method, neighbours), so
// runs of different methods stand side by side (migration 0005).
struct RunKey {
  std::int64_t parameter_set = 0, classification = 0;
  std::string measure;
  std::string method;          // "exact" or "approx checks=... <index parameters>"
  std::int64_t neighbors = 0;  // approx: k; 0 for exact
};
struct RunInputs {
  std::int64_t classification_version = 0;
  std::string fingerprint;
  double sigma = 0;
  std::vector<std::int64_t> labels;  // class id per ranked mesh (empty: not recorded, before schema 10)
};
struct StoredRun {
  std::int64_t id = 0;
  RunInputs inputs;
};
std::optional<StoredRun> find_run(const Connection& db, const RunKey& key);
// The runs of (parameter set, classification, measure) whose method is `method` ("exact",
// "approx" for any approximate setting, a full method string, or "" for any), with their
// state (view distinction_status), fresh ones first, newest first.
struct RunRow {
  std::int64_t id = 0;
  std::string classification, measure, method, computed_at, state;
  std::int64_t neighbors = 0;
  double sigma = 0;
};
std::vector<RunRow> runs_for(const Connection& db, std::int64_t parameter_set, std::int64_t classification,
                             const std::string& measure, const std::string& method);
// Creates the run or updates its inputs (and computed_at) in place; returns its id.
std::int64_t upsert_run(const Connection& db, const RunKey& key, const RunInputs& inputs, std::optional<std::int64_t> existing);
std::size_t run_score_count(const Connection& db, std::int64_t run);
// Whether a parameter set's scale has any stored profile row.
bool profiles_exist(const Connection& db, std::int64_t parameter_set, std::size_t scale);
// Deletes a scale's stored profiles (an exact run over its budget keeps none).
void drop_scale_profiles(const Connection& db, std::int64_t parameter_set, std::size_t scale);
// Records the labels of a fresh run that has none (computed before schema 10).
void set_run_labels(const Connection& db, std::int64_t run, std::span<const std::int64_t> labels);
// Drops the run's scores and vertex maps of scales not in `kept` (all maps
// when !keep_maps).
void drop_run_scales(const Connection& db, std::int64_t run, std::span<const std::size_t> kept, bool keep_maps);

// Score of a stored row: NaN for NULL (unrankable); kAbsent where no row exists.
inline constexpr double kAbsent = std::numeric_limits<double>::infinity();
// What a run holds that its meshes no longer explain: scores of regions not in the ranked
// regions (or of a scale past the set's), and vertex maps of meshes not ranked. Found by
// read_run_scores, deleted by drop_run_leftovers when the run is written.
struct RunLeftovers {
  std::int64_t run = 0;
  std::vector<std::pair<std::int64_t, std::int64_t>> scores;  // (region id, scale index)
  std::vector<std::int64_t> map_meshes;                       // ascending
};

// The run's stored scores per scale index (rows in `regions` order; kAbsent where none), for
// the scales listed; what it holds beyond `regions` and `meshes` goes into `leftovers`
// (a read: nothing is deleted).
std::vector<std::vector<double>> read_run_scores(const Connection& db, std::int64_t run, std::size_t scales,
                                                 std::span<const std::size_t> computed, const RegionTable& regions,
                                                 const RankedMeshes& meshes, RunLeftovers& leftovers);
// Deletes the leftovers (inside the caller's transaction).
void drop_run_leftovers(const Connection& db, const RunLeftovers& leftovers);

class ScoreWriter {
 public:
  ScoreWriter(const Connection& db, std::int64_t run);
  // Writes one score (NaN as NULL): an INSERT where there was none, else an UPDATE (which
  // leaves the region index alone).
  void put(std::int64_t region, std::size_t scale, double value, bool existed);

 private:
  Statement insert_, update_;
  std::int64_t run_;
};

// Class-mate ranks of a run (run_mate_keys and run_ranks, migration 0015; kept only by a run
// of all its parameter set's scales), one mesh's as stored: `each` entries per scale index
// (points x class-mates), scale after scale; the keys as uint32 and the places as uint16 or
// uint32 (`width` bytes). They are decoded where used (entries(), in the re-scoring workers):
// decoding all of SHREC07's 3.9 M entries on reading took 0.05 s of one thread.
struct StoredRanks {
  std::vector<unsigned char> keys, places;
  std::size_t each = 0, width = 0;
  // Entries [first, first + n) of scale `scale` into out (resized to n).
  void entries(std::size_t scale, std::size_t first, std::size_t n, std::vector<RelevantRank>& out) const;
};
// mesh id -> its ranks. Meshes whose two blobs do not fit each other or `scales` are left out.
using RunRanks = std::unordered_map<std::int64_t, StoredRanks>;
RunRanks read_run_ranks(const Connection& db, std::int64_t run, std::size_t scales);
// Stores one mesh's entries, `scales` in ascending scale order: the places, and the distance
// keys when `keys` (they change only with the mesh's class-mates; the stored ones are kept
// otherwise).
void write_run_ranks(const Connection& db, std::int64_t run, std::int64_t mesh,
                     std::span<const std::vector<RelevantRank>* const> scales, bool keys);
void delete_run_ranks(const Connection& db, std::int64_t run);  // both tables

// Meshes removed since the last exact recompute (id, content hash), whose profile columns
// remain (removed_meshes, migration 0013).
std::vector<std::pair<std::int64_t, std::string>> removed_meshes(const Connection& db);
// The stored pairs of every ranked mesh to the removed mesh (id, content hash) at one scale:
// out[(b * points + p)] for ranked mesh b. False when a ranked mesh's pair is missing or not
// fresh (for the ranked meshes in `need`, when given).
bool read_profile_column(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                         std::int64_t removed, const std::string& removed_hash, std::span<const char> need,
                         std::vector<float>& out);
// Deletes a removed mesh's remaining pairs, its kept descriptors and its removed_meshes row.
void forget_removed_mesh(const Connection& db, std::int64_t removed, const std::string& removed_hash);
// A removed mesh's descriptors at one scale, kept by Database::remove (removed_descriptors,
// migration 0019): ps.points rows of ps.dimension floats in point order. False when any is
// missing or of the wrong size.
bool read_removed_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, std::int64_t removed,
                              std::vector<float>& out);

// Per ranked mesh, how many vertex maps the run has.
std::vector<std::size_t> vertex_map_counts(const Connection& db, std::int64_t run, const RankedMeshes& meshes);
void write_vertex_map(const Connection& db, std::int64_t run, std::int64_t mesh, std::size_t scale, std::span<const float> values);

}  // namespace distinct::detail
