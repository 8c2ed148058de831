// The store: one SQLite file holding meshes (with geometry), classifications, descriptor
// parameter sets, regions and descriptors, and what each derived row was computed from.
// Schema: migrations/*.sql, views: sql/views.sql, both documented in the README.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "distinct/ann.h"
#include "distinct/classification.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/evaluation.h"
#include "distinct/profile_runner.h"
#include "distinct/status.h"

namespace distinct {

struct OpenOptions {
  bool create = false;     // create the file (and schema) if it does not exist
  bool read_only = false;  // never write; an out-of-date schema is then an error, not upgraded
  // Test hook: cap the file at this many pages (PRAGMA max_page_count) to simulate a full disk.
  std::int64_t max_pages = 0;
  // One process writes at a time (SQLite's write lock; readers never wait in WAL mode). A
  // writer that finds the lock held waits for it, up to this long (default: as long as it
  // takes, so an ingest started during a long recompute runs after it), then fails io_error
  // "database is locked".
  double lock_timeout_seconds = std::numeric_limits<double>::infinity();
  // Called once when a wait for the lock has lasted a second (the CLI says it is waiting).
  std::function<void()> on_lock_wait;
};

struct MeshRow {
  std::int64_t id = 0;
  std::string name;          // unique; the file stem unless ingested otherwise
  std::string source_path;   // where it came from
  std::string format;        // obj | off | ply
  std::string content_hash;  // SHA-256 of the stored geometry
  std::size_t vertices = 0, triangles = 0, dropped_triangles = 0;
  double radius_max = 0;
  std::size_t regions = 0;   // stored regions over all parameter sets
};

struct ClassRow {
  std::string classification;
  std::string name;
  std::string parent;        // empty at the root
  std::size_t members = 0;   // meshes directly in this class
};

struct ClassificationRow {
  std::string name;
  std::int64_t version = 0;  // bumped by every change; derived scores record it
  std::string source;        // imported from
  std::size_t classes = 0, members = 0;
  std::size_t pending = 0;   // named models not in the database (attached when ingested)
};

struct ParameterSetRow {
  std::int64_t id = 0;
  std::string kind;          // descriptor kind
  int version = 0;           // descriptor version
  std::string parameters;    // descriptor parameters, canonical JSON
  std::size_t dimension = 0, points = 0;
  std::uint64_t seed = 0;
  std::string scales;        // JSON array
  std::size_t meshes = 0;    // meshes with stored descriptors (fresh or stale)
};

// What a parameter set's learned map (IngestOptions::hsd.projection) was learned on, against
// a classification's members (Database::projection_use).
struct ProjectionUse {
  std::string id;                    // the map's id; empty: the descriptors are not mapped
  bool provenance = false;           // the map names its training meshes (Projection::trained_on)
  std::size_t trained_meshes = 0;    // how many it names
  std::size_t members = 0;           // the classification's members with descriptors
  std::size_t members_trained = 0;   // of them, those whose content is among the training meshes
};

struct StaleRow {
  std::string mesh;
  std::int64_t parameter_set_id = 0;
  std::string reason;        // "missing" or "mesh changed"
};

struct DistinctionRunRow {
  std::string classification;
  std::int64_t parameter_set_id = 0;
  std::string measure;
  std::string computed_at;
  std::string state;  // "fresh", "stale: classification changed", "stale: meshes changed"
  std::string method;         // "exact", or "approx checks=... <index parameters>"
  std::size_t neighbors = 0;  // approx: nearest descriptors per query
};

// A stored set of retrieval selections (view selection_status).
struct SelectionRow {
  std::string classification, method, scope, settings;
  std::size_t meshes = 0, regions = 0;
  std::string state;  // "fresh" or "stale: ..."
};

// A stored query target set (table target_sets): what a one-off query reads instead of
// selecting the targets' regions afresh.
struct TargetSetRow {
  std::string classification, selection, created_at;
  std::size_t meshes = 0, bytes = 0;
};

struct StoreStatus {
  int schema_version = 0;
  std::string path;
  std::size_t meshes = 0, regions = 0, descriptors = 0, classifications = 0, dropped_triangles = 0;
  std::vector<ParameterSetRow> parameter_sets;
  std::vector<ClassificationRow> classification_rows;
  std::vector<DistinctionRunRow> distinction_runs;
  std::vector<SelectionRow> selections;  // retrieval selections kept by `distinct eval`
  std::vector<TargetSetRow> target_sets;  // kept by queries (docs/retrieval.md "Queries from the store")
  std::size_t stale_total = 0;   // (mesh, parameter set) pairs needing descriptors
  std::vector<StaleRow> stale;   // the first few of them
  bool checked = false;               // the file was checked (PRAGMA quick_check)
  bool deep = false;                  // ... and every blob's size (status(..., deep = true))
  bool incomplete = false;            // tables dropped outside distinct (named in damage): nothing else was read
  std::vector<std::string> damage;    // what the check found (empty: sound)
};

struct IngestProgress {
  std::size_t done = 0, total = 0;  // files finished / to do
  std::string current;              // file just finished
};

struct IngestFailure {
  std::string path;
  Status status;
};

struct IngestOptions {
  // Region sampling: a database remembers how it was made. Each of points, seed and scales
  // left unset is taken from the base parameter set: `parameter_set` if given, else the
  // database's only one, else (an empty database) the defaults of SamplingOptions and
  // DescribeOptions (128 points, seed 1, scales 0.25, 0.5, 1, 2). Setting one to a value other
  // than the base set's makes (or reuses) another parameter set; IngestReport says which.
  // With several parameter sets and no `parameter_set`, all three must be set.
  std::int64_t parameter_set = 0;
  std::optional<std::uint32_t> points;        // regions per mesh, 1 .. kMaxRegionPoints
  std::optional<std::uint64_t> seed;          // sampling seed
  std::optional<std::vector<double>> scales;  // region radius / radius_max, each positive, finite, <= 100
  HsdOptions hsd;                 // descriptor parameters (not remembered: other values are another set)
  bool replace = false;           // a different mesh under an existing name replaces it
  bool keep_duplicates = false;   // store identical content under another name too (benchmarks
                                  // such as SHREC 2007 and the PSB contain exact copies)
  std::string classification;     // with class_name: put every ingested mesh into this class
  std::string class_name;
  unsigned threads = 2;           // descriptor workers
  std::size_t batch = 8;          // meshes per write transaction
  bool check_integrity = true;    // PRAGMA quick_check before writing: corruption if damaged
  std::function<void(const IngestProgress&)> progress;  // called from the calling thread
};

struct IngestReport {
  std::size_t files = 0;       // mesh files found
  std::size_t added = 0, replaced = 0, duplicates = 0;
  std::size_t described = 0;   // stored meshes that got descriptors for this parameter set
  std::int64_t parameter_set_id = 0;   // the set described with (0: nothing was stored)
  bool parameter_set_created = false;  // ... created by this ingest
  std::size_t parameter_sets_before = 0;  // sets the database had before
  std::vector<IngestFailure> failures;   // files skipped with the reason
  std::vector<std::string> notes;        // e.g. "b.off: same content as mesh a"
  double seconds = 0;
};

struct ClassifyReport {
  std::size_t classes = 0;            // classes defined
  std::size_t assigned = 0;           // meshes placed in a class
  std::size_t absent = 0;             // named models not in the database (kept pending)
  std::vector<std::string> absent_examples;  // the first few of them
  std::int64_t version = 0;           // the classification's version after the import
  bool unchanged = false;             // the import equals what was stored: nothing was written
};

struct RecomputeProgress {
  std::string stage;               // "profiles scale 0.25", "scores"
  std::size_t done = 0, total = 0;  // chunks of that stage
};

struct RecomputeOptions {
  std::string classification;       // empty: the only classification in the database
  std::int64_t parameter_set = 0;   // 0: the only parameter set in the database
  std::vector<double> scales;       // scales to compute (values of the parameter set); empty: all
  Measure measure = Measure::dcg;   // the retrieval statistic that is the distinction
  double sigma = 0.1;               // vertex maps: Gaussian sigma as a fraction of radius_max
  // Vertex maps (Sec. 3.4) are computed when read (Database::vertex_map), from the run's scores.
  // With store_vertex_maps the run also keeps them in the vertex_maps table (for SQL readers),
  // rewriting those of the meshes with a changed score; without it the run's stored maps are
  // dropped (an add or remove changes most meshes' scores: rewriting every map was half of it).
  bool store_vertex_maps = false;
  std::size_t chunk_meshes = 32;    // profile work committed per transaction
  bool memory_map = false;          // read the database through mmap, not read() (slower here: docs/measurements.md)
  // Approximate distinction (docs/approximate.md "Approximate distinction"): rank meshes by each
  // descriptor's `neighbors` nearest descriptors from the scale's FLANN index instead of
  // all-pairs profiles. No profiles are computed or stored; the index is kept in the database.
  bool approximate = false;
  std::size_t neighbors = 256;
  int checks = 1024;                // FLANN leaves visited per query (recall vs time)
  AnnParams ann;
  unsigned threads = 2;
  // PRAGMA quick_check of what the run writes before writing it (the schema and freelist, the
  // run's tables, the profiles before pairs are stored): corruption if damaged. Damage
  // elsewhere in the file is left to `status` / Database::status(check), which reads every page.
  bool check_integrity = true;
  std::function<void(const RecomputeProgress&)> progress;
  // Who computes the exact profiles' chunks (distinct/profile_runner.h); null: this process.
  // Not owned; distinct-mpi passes its MPI runner. Approximate runs do not use it.
  ProfileRunner* runner = nullptr;
};

struct RecomputeReport {
  std::size_t meshes = 0;           // meshes with fresh descriptors: the ranked database
  std::size_t pairs_computed = 0;   // (mesh, target, scale) profiles computed now
  std::size_t pairs_reused = 0;     // ... found fresh in the database
  std::size_t scores = 0;           // (region, scale) distinctions computed
  std::size_t unrankable = 0;       // ... of which NULL (class without another member)
  std::size_t scores_written = 0;   // ... of which differed from the stored run and were written
  // (region, scale) profile rows ranked now: all of them, but after a relabel only those of
  // the classes a mesh left or joined (the others cannot change; docs/measurements.md "Incremental steps").
  std::size_t rows_ranked = 0;
  // (region, scale) re-scored from the run's stored class-mate ranks and the distances to the
  // meshes added or removed since, without reading their profile rows (docs/distinction.md).
  std::size_t rows_rescored = 0;
  std::size_t vertex_maps_written = 0;  // (mesh, scale) vertex maps stored (store_vertex_maps: meshes with a changed score)
  bool scores_were_fresh = false;   // nothing changed since the last recompute: nothing written
  // Tables, indexes and triggers the file lacked (dropped outside distinct) and made again,
  // empty, before the run: what they held is recomputed (the run is not taken as fresh).
  std::vector<std::string> restored;
  double profile_seconds = 0, score_seconds = 0;
  // Where the profile time goes: reading descriptors, the distance kernel, writing profile rows
  // (including their commits; from scratch on a second thread while the kernel runs, so
  // only the time the kernel then waited for the writes adds to the whole).
  double descriptor_read_seconds = 0, kernel_seconds = 0, profile_write_seconds = 0, profile_write_wait_seconds = 0;
  double profile_read_seconds = 0;  // reading the stored profiles (values and freshness), one pass per scale
  double vertex_map_seconds = 0;  // computing and writing vertex maps (part of score_seconds)
  // Approximate runs: FLANN indexes built from scratch (and why), points added to / removed
  // from stored indexes, time to load/update/build them and to search.
  std::size_t ann_built = 0, ann_added = 0, ann_removed = 0;
  std::vector<std::string> ann_build_reasons;
  // Approximate runs' neighbour lists (one per region and scale; docs/approximate.md "Approximate
  // distinction"): searched in the index (new meshes, lists holding a removed point, all after
  // a rebuild), merged with the points added since they were searched (the other lists
  // when points were added), and kept as stored (the rest: a relabel searches nothing).
  std::size_t ann_lists_searched = 0, ann_lists_merged = 0, ann_lists_kept = 0;
  // ann_index_seconds: reading, updating and storing indexes, and waiting for builds (a scale's
  // index is built on a second thread while the scale before it is searched).
  double ann_index_seconds = 0, ann_search_seconds = 0;
};

// A read-only query's result: each value with its SQLite type; integers, reals and text as
// SQLite's text form of the value, blobs as their bytes.
struct QueryResult {
  enum class Type { null, integer, real, text, blob };
  struct Value {
    Type type = Type::null;
    std::string text;                 // integer / real / text (empty for NULL and blobs)
    std::vector<std::uint8_t> bytes;  // blob: its bytes (empty otherwise)
    // integer / real: the value itself (text is SQLite's form, 15 significant digits for reals)
    std::int64_t integer = 0;
    double real = 0;
  };
  std::vector<std::string> columns;
  std::vector<std::vector<Value>> rows;
};

// Limits of Database::query, so one statement cannot run or grow without end (a recursive
// CTE of 1e9 rows). 0 turns a limit off.
struct QueryLimits {
  double timeout_seconds = 60;                  // wall time, checked every 10,000 SQLite steps
  std::size_t max_rows = 1'000'000;             // rows returned
  std::size_t max_bytes = std::size_t(1) << 30; // bytes of values returned (text and blobs)
};

// ---- Reading back what the store holds (README "Use it from C++"). Every read returns
// copies the caller owns; arrays are contiguous and copied once from SQLite. ----

// A stored mesh: its geometry as ingested and its normalization frame.
struct StoredMesh {
  std::int64_t id = 0;
  std::string name;
  Mesh mesh;           // vertices and triangles, as read_mesh produced them at ingest
  SurfaceFrame frame;  // centre, radius_max (the unit of the scales), radius_rms, area
};

// The regions of one mesh for one parameter set, by point index.
struct StoredRegions {
  std::int64_t mesh_id = 0, parameter_set_id = 0;
  std::vector<std::int64_t> region_ids;  // regions.id: the key of distinctions in SQL
  std::vector<Vec3> centres;             // region centres on the surface
  std::vector<Vec3> normals;             // unit normals there
  std::vector<double> scales;            // the parameter set's scales (x radius_max)
  bool fresh = false;                    // computed from the mesh's current content
};

// Descriptors of one mesh: for each scale listed, points x dimension floats, row-major.
struct StoredDescriptors {
  std::int64_t mesh_id = 0, parameter_set_id = 0;
  std::vector<std::size_t> scale_indices;  // which scales of the parameter set, in order
  std::vector<double> scales;              // their values
  std::size_t points = 0, dimension = 0;
  bool fresh = false;                      // computed from the mesh's current content
  std::vector<float> values;               // [scale (as listed)][point][dimension]
  const float* at(std::size_t listed_scale, std::size_t point) const {
    return values.data() + (listed_scale * points + point) * dimension;
  }
};

// Every descriptor of one scale of a parameter set, over all meshes whose descriptors are
// fresh (the database recompute ranks): rows grouped by mesh (ascending id), by point within.
struct ScaleDescriptors {
  std::int64_t parameter_set_id = 0;
  std::size_t scale_index = 0;
  double scale = 0;
  std::size_t points = 0, dimension = 0;  // per mesh; floats per row
  std::vector<std::int64_t> mesh_ids;     // one per mesh
  std::vector<std::int64_t> region_ids;   // one per row
  std::vector<float> values;              // rows x dimension
  // A view for the distinction kernels (valid while this object lives).
  DescriptorSet set() const;
};

// Which distinction run to read.
struct ScoreQuery {
  std::string classification;      // empty: the only classification
  std::int64_t parameter_set = 0;  // 0: the only parameter set
  double scale = 1.0;              // a scale of the parameter set (x radius_max)
  Measure measure = Measure::dcg;
  // Which run, when runs of several methods stand side by side: "exact", "approx" (any
  // approximate setting), a full method string as `distinct status` shows it, or "" (any).
  // Of the runs that match, a fresh one is preferred, then the newest.
  std::string method;
  // A stale run (its classification or the ranked meshes changed since it was computed) is
  // an error, ErrorCode::stale, unless this is set; then it is returned with fresh == false.
  bool allow_stale = false;
};

// The run scores come from, and whether it is still fresh (view distinction_status).
struct RunInfo {
  std::int64_t run_id = 0;
  std::string classification, measure, method, computed_at;
  std::size_t neighbors = 0;  // approx runs: nearest descriptors per query
  double sigma = 0;           // vertex maps: Gaussian sigma / radius_max
  std::string state;          // "fresh", "stale: classification changed", "stale: meshes changed"
  bool fresh = false;
};

// Distinction of each region of a mesh at one scale, by point index.
struct RegionScores {
  RunInfo run;
  std::vector<std::int64_t> region_ids;
  std::vector<Vec3> centres;
  // The score in [0, 1]; empty where the region cannot be ranked (stored NULL: its class has
  // no other member, or the mesh is unclassified) or has no stored score.
  std::vector<std::optional<double>> scores;
};

// Quantiles of every region score of one run at one scale (the whole database's, not one
// mesh's): what a picture's colour map spans so that meshes compare and the range that occurs
// fills the colours (docs/pictures.md "Colour ranges").
struct ScoreRange {
  RunInfo run;
  double lo = 0, hi = 1;     // the lower and upper quantile asked for
  std::size_t count = 0;     // rankable scores they are taken from
};

// Distinction of each vertex of a mesh at one scale (Sec. 3.4); NaN where no region is near.
struct StoredVertexMap {
  RunInfo run;
  std::vector<float> values;  // one per vertex of StoredMesh::mesh
};

// An open database. Not thread-safe: use one Database per thread (SQLite WAL lets readers in
// other processes or threads work while one writes).
class Database {
 public:
  // Opens (and with options.create, creates) the database at `path`, applying missing schema
  // migrations in one transaction. A database written by a newer version is refused and left
  // untouched. Errors: not_found (no file, create not set), corruption (not a distinct
  // database or damaged), not_supported (newer schema), io_error (cannot read/write).
  static Result<std::unique_ptr<Database>> open(const std::string& path, const OpenOptions& options = {});
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  const std::string& path() const;
  int schema_version() const;

  // Ingests mesh files and directories (recursively: .obj, .off, .ply). Each mesh is stored
  // with its regions and descriptors in the same transaction, so a mesh is either complete or
  // absent. Identical content is skipped; a different mesh under an existing name is an error
  // unless options.replace. A file that fails is reported in the result and skipped.
  // Errors (whole call): invalid_argument (bad options or no such path), io_error, corruption.
  Result<IngestReport> ingest(const std::vector<std::string>& paths, const IngestOptions& options = {});

  // Creates or replaces the classification `name` with `classification`'s classes; models are
  // matched to meshes by name, or by "m" + id (PSB files are m<ID>.obj). Absent models are
  // kept pending and attached when a mesh of that name is ingested.
  Result<ClassifyReport> classify(const std::string& name, const Classification& classification,
                                  const std::string& source = "");

  Result<std::vector<MeshRow>> meshes();
  Result<std::vector<ClassRow>> classes(const std::string& classification = "");
  // Removes meshes by name with everything derived from them; not_found names the first unknown
  // (nothing is removed then). A name given twice is removed once.
  Result<std::size_t> remove(const std::vector<std::string>& names);
  // Moves `mesh` into `class_name` of `classification` (the class is created at the root if
  // new). An unknown classification is not_found unless `create_classification` is set, so a
  // mistyped name does not silently start a new one. An empty name is the only
  // classification (invalid_argument when there are several), or "default" when there is none
  // and `create_classification` is set.
  Status relabel(const std::string& classification, const std::string& mesh, const std::string& class_name,
                 bool create_classification = false);
  // With `check`, also reads every page (PRAGMA quick_check, ~0.7 s per GB cached, up to
  // ~20 s per GB from disk) and reports damage in StoreStatus::damage.
  // Tables, indexes and triggers missing from the file (dropped outside distinct) are always
  // reported in StoreStatus::damage (recompute makes them again). With `deep`, also every
  // stored blob's size against what its row says it holds (geometry, descriptors and their
  // count per region, profiles, vertex maps, index slots): a shortened blob is damage even
  // where SQLite's pages are sound.
  Result<StoreStatus> status(std::size_t stale_limit = 10, bool check = true, bool deep = false);
  // Brings distance profiles, distinctions and vertex maps up to date for one parameter set
  // and classification, computing only what is stale: adding k meshes to m costs k x m
  // profile work, removing one none, a new or changed classification only re-ranking.
  // Profiles are committed per chunk of meshes, so an interrupted recompute resumes where it
  // stopped. Errors: invalid_argument (bad options; several parameter sets or classifications
  // and none chosen; a scale the parameter set lacks; a read-only database), not_found (no
  // parameter set or classification, or not the one named), corruption (stored rows that do
  // not match their parameter set), io_error and resource_limit (the disk or memory).
  Result<RecomputeReport> recompute(const RecomputeOptions& options = {});
  // Runs one read-only SQL statement: SELECT, WITH, EXPLAIN, and read-only PRAGMAs that
  // inspect the schema or the file (table_info, index_list, integrity_check, user_version,
  // ...). ATTACH, DETACH, pragmas that set anything, fts3_tokenizer() and load_extension()
  // are refused by an authorizer before the statement runs (docs/store.md "SQL"). Errors:
  // invalid_argument (bad SQL, a write, a refused operation, more than one statement),
  // resource_limit (a limit of `limits` was reached; the message names it).
  Result<QueryResult> query(const std::string& sql, const QueryLimits& limits = {});

  // Reads (any database, read-only ones included). Errors common to all: not_found (no such
  // mesh, parameter set, classification or run), invalid_argument (an ambiguous default: the
  // database has several parameter sets or classifications; a scale the set lacks),
  // corruption (stored rows that do not match their schema).
  //
  // The stored mesh, by name or by id.
  Result<StoredMesh> mesh(const std::string& name);
  Result<StoredMesh> mesh(std::int64_t id);
  // The regions of `mesh` for `parameter_set` (0: the only one).
  Result<StoredRegions> regions(const std::string& mesh, std::int64_t parameter_set = 0);
  // Its descriptors at one scale (a value of the set's scales), or at all with nullopt.
  Result<StoredDescriptors> descriptors(const std::string& mesh, std::int64_t parameter_set = 0,
                                        std::optional<double> scale = std::nullopt);
  // Every fresh descriptor of one scale of a parameter set, in one pass (for retrieval and
  // evaluation, which load a database at a time).
  Result<ScaleDescriptors> scale_descriptors(double scale, std::int64_t parameter_set = 0);
  // The distinction of each region of `mesh` from the run `query` names, with the run's
  // freshness. Errors also: stale (the run is out of date and !query.allow_stale), not_found
  // (no run: recompute first).
  Result<RegionScores> region_scores(const std::string& mesh, const ScoreQuery& query = {});
  // The vertex map of `mesh` from that run; errors as region_scores, and not_found when the
  // run was computed without vertex maps.
  Result<StoredVertexMap> vertex_map(const std::string& mesh, const ScoreQuery& query = {});
  // The `lower` and `upper` quantiles (0 <= lower <= upper <= 1; nearest rank) of the region
  // scores of the run `query` names at its scale, over every mesh. Errors as region_scores,
  // invalid_argument for quantiles out of order or range, not_found when the run has no
  // rankable score at that scale.
  Result<ScoreRange> score_range(const ScoreQuery& query = {}, double lower = 0.05, double upper = 0.95);

  // ---- Retrieval (paper Sec. 5; distinct/evaluation.h, docs/retrieval.md "How it ranks") ----
  //
  // Leave-one-out retrieval over every classified mesh with fresh descriptors: each query
  // ranks every other mesh, each represented by the regions its method selects, and the
  // lists are scored as the PSB tools do. Needs the exact distinction (dcg) of the
  // classification and its distance profiles: errors not_found / stale name the recompute
  // command; invalid_argument for K = 0, K above the regions selected, or nothing to rank.
  Result<EvaluationReport> evaluate(const EvaluationOptions& options = {});
  // A descriptor map learned from this database's classified meshes (distinct/projection.h),
  // to describe a database with (IngestOptions::hsd.projection): another one, or this one for
  // queries from outside it. Its trained_on names every classified mesh's content: a metric
  // fitted on the meshes it later ranks has seen those queries' classes (projection_use).
  // Errors: not_found (no such classification or parameter set), invalid_argument (nothing to
  // learn from).
  Result<LearnedProjection> learn_projection(const std::string& classification = "", std::int64_t parameter_set = 0,
                                             const ProjectionLearning& options = {});
  // Whether a parameter set's descriptors are mapped by a learned projection, and how many of
  // a classification's members (classified meshes with descriptors: evaluate's queries) the
  // map was learned on. Errors: not_found (no such classification or parameter set).
  Result<ProjectionUse> projection_use(const std::string& classification = "", std::int64_t parameter_set = 0);
  // The meshes of the store ranked for one query: a stored mesh by name (left out of the
  // targets), or any mesh (sampled and described like the store's meshes). Target regions
  // are selected by the stored scores (the paper's protocol). Errors as evaluate, and
  // invalid_argument for a mesh the descriptor cannot describe.
  Result<RetrievalReport> retrieve(const std::string& mesh, const RetrievalQuery& query = {});
  Result<RetrievalReport> retrieve(const Mesh& mesh, const std::string& label, const RetrievalQuery& query = {});
  // Mesh saliency (Lee et al. 2005) at every vertex of `mesh`: the stored values
  // (vertex_saliency, shared with retrieval's saliency selection) when they are of the mesh's
  // current content, else computed and, unless the database is read-only, stored.
  Result<std::vector<float>> vertex_saliency(const std::string& mesh);
  // For many queries: read the targets' selection and descriptors (and build the FLANN index
  // when `settings.search` is flann) once, then answer each query from memory. A query
  // through `prepared` fails with `stale` when the distinction it selected by, the meshes or
  // their classes changed since, and with invalid_argument when it was prepared from another
  // open database. Errors of prepare_retrieval as retrieve's.
  Result<PreparedRetrieval> prepare_retrieval(const RetrievalQuery& query = {});
  Result<RetrievalReport> retrieve(const std::string& mesh, const PreparedRetrieval& prepared);
  Result<RetrievalReport> retrieve(const Mesh& mesh, const std::string& label, const PreparedRetrieval& prepared);

 private:
  struct Impl;
  explicit Database(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace distinct
